//! The AIV: a rigid body with the vehicle's footprint (see [`crate::physics`]), pushed by two
//! DC-motor-driven wheels with a traction limit, lateral tyre forces and rolling resistance,
//! over the static colliders of a world, steered by [`crate::controller`].

use feel_sensors::GroundTruth;
use nalgebra::{Point2, Vector2};

use crate::controller::{ControllerParams, MotionCommand, PathTracker, WheelSpeedLoop};
use crate::error::SimError;
use crate::physics::{PhysicsWorld, VehicleBody};
use crate::scenario::Scenario;
use crate::track::TrackGeometry;

/// Standard gravity, m/s² (normal loads of the wheels; the plane of motion has no gravity).
pub const G_MPS2: f64 = 9.806_65;
/// Speed below which a vehicle at the end of its track counts as stopped, m/s.
const STOPPED_MPS: f64 = 0.01;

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
    fn is_valid(&self) -> bool {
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

/// State of one driven wheel.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Wheel {
    /// Lateral position of the contact point in the body frame, m (left positive).
    y_m: f64,
    /// Wheel angular speed, rad/s (positive drives forward).
    speed_radps: f64,
    /// Whether the tyre force was at the traction limit in the last step.
    slipping: bool,
    speed_loop: WheelSpeedLoop,
}

/// Longitudinal tyre force, N, and the wheel speed at the end of the step, rad/s, for motor
/// voltage `volts` and ground speed `ground_mps` of the contact point along the wheel.
/// The wheel speed is integrated implicitly (the slip stiffness against the small wheel
/// inertia is stiff); above the traction limit μ·N the force saturates and the wheel slips.
fn wheel_force(
    p: &VehicleParams,
    wheel: &mut Wheel,
    volts: f64,
    ground_mps: f64,
    dt_s: f64,
) -> f64 {
    let r = p.wheel_radius_m;
    let stall = p.wheel_stall_torque_nm();
    let k_m = stall / p.wheel_no_load_radps(); // back-EMF slope of the linear motor curve
    let drive = stall * volts / p.motor_max_v;
    let j_dt = p.wheel_inertia_kgm2 / dt_s;
    let c = p.slip_stiffness_n_per_mps;
    let omega = (j_dt * wheel.speed_radps + drive + r * c * ground_mps) / (j_dt + k_m + r * r * c);
    let force = c * (r * omega - ground_mps);
    let limit = p.friction_mu * p.wheel_normal_n();
    if force.abs() <= limit {
        wheel.speed_radps = omega;
        wheel.slipping = false;
        force
    } else {
        let force = limit.copysign(force);
        wheel.speed_radps = (j_dt * wheel.speed_radps + drive - r * force) / (j_dt + k_m);
        wheel.slipping = true;
        force
    }
}

/// The vehicle in its world: physics, wheels, controller, track progress and ground truth.
pub struct VehicleSim {
    physics: PhysicsWorld,
    body: VehicleBody,
    params: VehicleParams,
    controller: ControllerParams,
    /// Speed profile, path tracker and the controller's progress along the track.
    tracker: PathTracker,
    /// Left, right.
    wheels: [Wheel; 2],
    cruise_mps: f64,
    dt_s: f64,
    dt_us: u64,
    steps: u64,
    calibration_steps: u64,
    /// World velocity of the reference point after the last step, m/s.
    velocity: Vector2<f64>,
    /// Body-frame acceleration over the last step, m/s².
    accel_body: Vector2<f64>,
}

impl VehicleSim {
    /// The scenario's vehicle with the default [`VehicleParams`] and [`ControllerParams`],
    /// standing at the start of its track.
    pub fn new(scenario: &Scenario) -> Result<Self, SimError> {
        Self::with_params(
            scenario,
            VehicleParams::default(),
            ControllerParams::default(),
        )
    }

    /// The scenario's vehicle with the given parameters.
    pub fn with_params(
        scenario: &Scenario,
        params: VehicleParams,
        controller: ControllerParams,
    ) -> Result<Self, SimError> {
        if !params.is_valid() {
            return Err(SimError::Params);
        }
        let dt_s = 1.0 / scenario.physics_hz;
        let mut physics = PhysicsWorld::new(&scenario.world, dt_s)?;
        let (start, heading) = scenario.track.start_pose();
        let body = VehicleBody::new(
            &mut physics,
            &params,
            start,
            heading,
            scenario.physics_stepping,
        );
        let wheel = |y_m| Wheel {
            y_m,
            speed_radps: 0.0,
            slipping: false,
            speed_loop: WheelSpeedLoop::new(),
        };
        Ok(Self {
            physics,
            body,
            params,
            controller,
            tracker: PathTracker::new(
                controller,
                TrackGeometry::new(&scenario.track),
                scenario.laps,
            ),
            wheels: [
                wheel(params.wheel_track_m / 2.0),
                wheel(-params.wheel_track_m / 2.0),
            ],
            cruise_mps: scenario.speed_mps(),
            dt_s,
            dt_us: (1e6 / scenario.physics_hz).round() as u64,
            steps: 0,
            calibration_steps: (scenario.calibration_s * scenario.physics_hz).round() as u64,
            velocity: Vector2::zeros(),
            accel_body: Vector2::zeros(),
        })
    }

    /// One physics step of 1/physics_hz s. The vehicle stands still for `calibration_s`,
    /// then follows the track for `laps` laps at `speed_kmh` and stops at the end.
    /// `control_pose` is the pose (position m, heading rad) the controller steers by:
    /// `None` = ground truth; the runner passes the fused estimate when control is Estimate.
    pub fn step(&mut self, control_pose: Option<(Point2<f64>, f64)>) {
        let volts = if self.steps < self.calibration_steps {
            [0.0; 2]
        } else {
            let pose = control_pose.unwrap_or_else(|| self.pose());
            let cmd = self.tracker.update(pose, self.cruise_mps, self.dt_s);
            self.wheel_voltages(cmd)
        };
        self.step_with_voltages(volts);
    }

    /// Motor voltages from the wheel speed loops for a body motion command.
    fn wheel_voltages(&mut self, cmd: MotionCommand) -> [f64; 2] {
        let p = &self.params;
        let no_load = p.wheel_no_load_radps();
        let mut volts = [0.0; 2];
        for (v, w) in volts.iter_mut().zip(&mut self.wheels) {
            // A wheel at lateral offset y moves at v − ω·y (y left positive).
            let target = (cmd.speed_mps - cmd.yaw_rate_radps * w.y_m) / p.wheel_radius_m;
            *v = w.speed_loop.voltage(
                &self.controller,
                target,
                w.speed_radps,
                no_load,
                p.motor_max_v,
                self.dt_s,
            );
        }
        volts
    }

    /// One physics step with the given motor voltages (left, right), V, clamped to the motor's
    /// range, bypassing the controller: for motor identification and tests.
    pub fn step_with_voltages(&mut self, volts: [f64; 2]) {
        let p = self.params;
        let dt = self.dt_s;
        let (fwd, left) = self.body.axes();
        let origin = self.body.motion().origin_m;
        let com = self.body.com_m();
        // Rolling resistance of the wheels and the caster, C_rr·m·g against the motion of the
        // centre of mass, ramped in over `rolling_smoothing_mps`.
        let v_com = self.body.motion().com_velocity_mps;
        let speed = v_com.norm();
        let mut force = Vector2::zeros();
        if speed > 0.0 {
            let magnitude = p.rolling_resistance
                * p.mass_kg
                * G_MPS2
                * (speed / p.rolling_smoothing_mps).min(1.0);
            force -= v_com / speed * magnitude;
        }
        let mut torque = 0.0;
        for (wheel, v) in self.wheels.iter_mut().zip(volts) {
            let v = v.clamp(-p.motor_max_v, p.motor_max_v);
            let contact = origin + left * wheel.y_m;
            let vel = self.body.velocity_at(contact);
            let fx = wheel_force(&p, wheel, v, vel.dot(&fwd), dt);
            let limit = p.friction_mu * p.wheel_normal_n();
            let lateral_limit = (limit * limit - fx * fx).max(0.0).sqrt();
            let fy = (-p.lateral_stiffness_n_per_mps * vel.dot(&left))
                .clamp(-lateral_limit, lateral_limit);
            let f = fwd * fx + left * fy;
            let r = contact - com;
            force += f;
            torque += r.x * f.y - r.y * f.x;
        }
        self.body.step(&mut self.physics, force, torque);
        self.steps += 1;
        let velocity = self.body.velocity_at(self.body.motion().origin_m);
        let dv = (velocity - self.velocity) / dt;
        // World → body frame: the components along the body's axes.
        let (fwd, left) = self.body.axes();
        self.accel_body = Vector2::new(fwd.dot(&dv), left.dot(&dv));
        self.velocity = velocity;
    }

    /// Pose of the reference point: position (m) and heading (rad).
    pub fn pose(&self) -> (Point2<f64>, f64) {
        let m = self.body.motion();
        (m.origin_m, m.heading_rad)
    }

    /// Simulated time, µs.
    pub fn time_us(&self) -> u64 {
        self.steps * self.dt_us
    }

    /// Ground truth at the current step: pose, world velocity, body-frame acceleration from the
    /// velocity change over the last step, yaw rate.
    pub fn truth(&self) -> GroundTruth {
        let (position_m, heading_rad) = self.pose();
        GroundTruth {
            t_us: self.time_us(),
            position_m,
            heading_rad,
            velocity_mps: self.velocity,
            accel_body_mps2: self.accel_body,
            yaw_rate_radps: self.body.motion().yaw_rate_radps,
        }
    }

    /// Contacts of the vehicle with walls or obstacles so far (each new contact counts once).
    pub fn collisions(&self) -> u32 {
        self.physics.contacts_started()
    }

    /// Whether the end of the track has been reached and the vehicle has stopped.
    pub fn finished(&self) -> bool {
        self.tracker.arrived() && self.velocity.norm() < STOPPED_MPS
    }

    /// Distance driven along the track by the controller's reckoning, m (all laps).
    pub fn progress_m(&self) -> f64 {
        self.tracker.progress_m()
    }

    /// Signed distance of the true reference point from the track, m (left positive),
    /// searched near the controller's progress (the true and the steered-by pose differ by
    /// the localization error, well inside the search window).
    pub fn cross_track_error_m(&self) -> f64 {
        let geometry = self.tracker.geometry();
        let hint = self
            .tracker
            .progress_m()
            .rem_euclid(geometry.length_m().max(f64::MIN_POSITIVE));
        geometry
            .project(self.pose().0, hint, self.controller.projection_window_m)
            .lateral_m
    }

    /// Wheel angular speeds (left, right), rad/s.
    pub fn wheel_speeds_radps(&self) -> [f64; 2] {
        self.wheels.map(|w| w.speed_radps)
    }

    /// Whether each wheel (left, right) was at its traction limit in the last step.
    pub fn wheels_slipping(&self) -> [bool; 2] {
        self.wheels.map(|w| w.slipping)
    }

    /// The vehicle's parameters.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// Whether rapier stepped the world in the last step (see [`crate::physics::Stepping`]).
    pub fn near_contact(&self) -> bool {
        self.body.near_contact()
    }

    /// Physics step, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
}
