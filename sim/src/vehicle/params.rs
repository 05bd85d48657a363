//! The vehicle's physical parameters: mass, footprint, wheels, motors, gearbox and tyres.

/// Standard gravity, m/s² (normal loads of the wheels; the plane of motion has no gravity).
pub const G_MPS2: f64 = 9.806_65;

/// Physical parameters of the AIV. `Default` is the vehicle of the paper (§II, Fig. 1) where
/// the paper gives a number, otherwise a stated assumption for a small 2-wheel-drive robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleParams {
    /// Total mass, kg. Assumption: 2.5 kg (chassis, 2S 3000 mAh LiPo ≈ 0.2 kg, NUCLEO
    /// board, AWR1843 and DWM1001 boards, two gear motors).
    pub mass_kg: f64,
    /// Footprint length along the body x axis, m. Assumption: 0.30 m.
    pub length_m: f64,
    /// Footprint width, wheels included, m. Assumption: 0.25 m.
    pub width_m: f64,
    /// Distance of the footprint centre (and centre of mass, uniform density) ahead of the
    /// driven axle, m. Assumption: 0.03 m.
    pub chassis_offset_m: f64,
    /// Distance of the caster ahead of the driven axle, m. Assumption: 0.14 m (near the front
    /// edge). With `chassis_offset_m` it fixes the load split: the caster carries
    /// 0.03/0.14 ≈ 21 % of the weight.
    pub caster_offset_m: f64,
    /// Distance between the two driven wheels' contact points, m. Assumption: 0.21 m.
    pub wheel_track_m: f64,
    /// Driven wheel radius, m. Assumption: 65 mm wheels, 0.0325 m.
    pub wheel_radius_m: f64,
    /// Highest motor voltage, V: the paper's 5 V DC motors (§II), fed from the 2S LiPo
    /// (7.4 V nominal) through a driver limited to the motors' rated 5 V.
    pub motor_max_v: f64,
    /// Motor stall torque at 5 V, before the gearbox, N·m. Assumption: 8 mN·m, a small
    /// brushed 5 V motor (130/N20 class).
    pub motor_stall_torque_nm: f64,
    /// Motor no-load speed at 5 V, before the gearbox, rad/s. Assumption: 10 000 rpm.
    pub motor_no_load_radps: f64,
    /// Gearbox reduction (motor turns per wheel turn). Assumption: 20:1, which puts the
    /// no-load wheel surface speed at 1.70 m/s, 1.5× the 4 km/h maximum.
    pub gear_ratio: f64,
    /// Inertia of one wheel with the motor rotor seen through the gearbox, kg·m².
    /// Assumption: rotor 5·10⁻⁸ kg·m² × 20² = 2·10⁻⁵ kg·m² (the wheel itself adds little).
    pub wheel_inertia_kgm2: f64,
    /// Tyre–floor friction coefficient μ. Assumption: 0.8, rubber on a hard office floor.
    pub friction_mu: f64,
    /// Longitudinal tyre force per unit slip speed (r·ω − v), N per m/s, below the traction
    /// limit. Assumption: 150 N/(m/s): 5 cm/s of slip (≈5 % at 1 m/s, below the ≈10–20 %
    /// where rubber peaks) reaches the traction limit. With the force explicit in the body's
    /// velocity, 4 ms steps (250 Hz, the slowest allowed) keep stiffness·dt/(m/2) = 0.48,
    /// inside explicit Euler's bound of 2.
    pub slip_stiffness_n_per_mps: f64,
    /// Lateral tyre force per unit side-slip speed, N per m/s, below the traction limit.
    /// Assumption: 125 N/(m/s) (stiffness·dt/(m/2) = 0.4 with 4 ms steps).
    pub lateral_stiffness_n_per_mps: f64,
    /// Rolling resistance coefficient C_rr (force / weight). Assumption: 0.01, rubber on a
    /// hard floor.
    pub rolling_resistance: f64,
    /// Speed over which rolling resistance ramps up from zero, m/s (a smooth stand-in for
    /// the sign function, so the vehicle rests without chatter). Assumption: 0.01 m/s.
    pub rolling_smoothing_mps: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            mass_kg: 2.5,
            length_m: 0.30,
            width_m: 0.25,
            chassis_offset_m: 0.03,
            caster_offset_m: 0.14,
            wheel_track_m: 0.21,
            wheel_radius_m: 0.0325,
            motor_max_v: 5.0,
            motor_stall_torque_nm: 0.008,
            motor_no_load_radps: 10_000.0 * std::f64::consts::TAU / 60.0,
            gear_ratio: 20.0,
            wheel_inertia_kgm2: 2.0e-5,
            friction_mu: 0.8,
            slip_stiffness_n_per_mps: 150.0,
            lateral_stiffness_n_per_mps: 125.0,
            rolling_resistance: 0.01,
            rolling_smoothing_mps: 0.01,
        }
    }
}

impl VehicleParams {
    /// Stall torque at the wheel at full voltage, N·m (motor stall torque × gear ratio).
    pub fn wheel_stall_torque_nm(&self) -> f64 {
        self.motor_stall_torque_nm * self.gear_ratio
    }

    /// No-load wheel speed at full voltage, rad/s (motor no-load speed / gear ratio).
    pub fn wheel_no_load_radps(&self) -> f64 {
        self.motor_no_load_radps / self.gear_ratio
    }

    /// Normal load on one driven wheel, N: the weight minus the caster's share (moment
    /// balance about the axle), halved.
    pub fn wheel_normal_n(&self) -> f64 {
        self.mass_kg * G_MPS2 * (1.0 - self.chassis_offset_m / self.caster_offset_m) / 2.0
    }

    /// Whether every value is finite and positive (the offsets: caster ahead of the centre
    /// of mass).
    pub(super) fn is_valid(&self) -> bool {
        let all = [
            self.mass_kg,
            self.length_m,
            self.width_m,
            self.caster_offset_m,
            self.wheel_track_m,
            self.wheel_radius_m,
            self.motor_max_v,
            self.motor_stall_torque_nm,
            self.motor_no_load_radps,
            self.gear_ratio,
            self.wheel_inertia_kgm2,
            self.friction_mu,
            self.slip_stiffness_n_per_mps,
            self.lateral_stiffness_n_per_mps,
            self.rolling_smoothing_mps,
        ];
        all.iter().all(|v| v.is_finite() && *v > 0.0)
            && self.rolling_resistance.is_finite()
            && self.rolling_resistance >= 0.0
            && (0.0..self.caster_offset_m).contains(&self.chassis_offset_m)
    }
}
