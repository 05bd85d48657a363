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

/// A position/velocity fix, world frame: from the UWB tag's location engine (DWM1001) or from
/// the radar's own localization (AWR1843 point cloud matched to the map, Doppler
/// ego-velocity). One type for both, so the fusion core reads them with one piece of code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix<T: RealField + Copy> {
    /// When the fix reaches the fusion core (after the sensor's latency: UART for the UWB
    /// tag, frame processing for the radar), µs.
    pub t_us: TimeUs,
    /// When the ranging took place or the frame was measured, µs.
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

/// A fix from the UWB tag's location engine.
pub type UwbFix<T> = Fix<T>;

/// A fix from the radar's own localization.
pub type RadarFix<T> = Fix<T>;
