//! Messages the fusion core consumes. Times are integer microseconds of simulated (or
//! hardware) time, never accumulated floating-point seconds.

use nalgebra::{RealField, Vector2};

/// A point in time, microseconds since the start of the run.
pub type TimeUs = u64;

/// One MPU6050 sample as the firmware reads it (already converted from LSB to SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample<T: RealField + Copy> {
    /// When the sample was taken, µs.
    pub t_us: TimeUs,
    /// Specific force along the body x (forward) and y (left) axes, m/s².
    pub accel_body_mps2: Vector2<T>,
    /// Yaw rate about the body z axis (up), rad/s, counter-clockwise positive.
    pub gyro_z_radps: T,
}

/// A position/velocity fix from the UWB tag's location engine (DWM1001), world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UwbFix<T: RealField + Copy> {
    /// When the fix reaches the fusion core (after UART latency), µs.
    pub t_us: TimeUs,
    /// When the ranging took place, µs.
    pub t_meas_us: TimeUs,
    /// Position (x, y), m.
    pub position_m: Vector2<T>,
    /// Velocity (vx, vy), m/s.
    pub velocity_mps: Vector2<T>,
    /// Variance of x and y, m².
    pub position_var_m2: Vector2<T>,
    /// Variance of vx and vy, (m/s)².
    pub velocity_var_m2ps2: Vector2<T>,
}

/// A position/velocity fix from the radar's own localization (AWR1843 point cloud matched
/// to the map; Doppler ego-velocity), world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarFix<T: RealField + Copy> {
    /// When the fix reaches the fusion core (after frame processing), µs.
    pub t_us: TimeUs,
    /// When the frame was measured, µs.
    pub t_meas_us: TimeUs,
    /// Position (x, y), m.
    pub position_m: Vector2<T>,
    /// Velocity (vx, vy), m/s.
    pub velocity_mps: Vector2<T>,
    /// Variance of x and y, m².
    pub position_var_m2: Vector2<T>,
    /// Variance of vx and vy, (m/s)².
    pub velocity_var_m2ps2: Vector2<T>,
    /// Distance to the nearest detected obstacle, m (`None` when nothing was detected); the
    /// `d` of ASA.
    pub nearest_m: Option<T>,
}
