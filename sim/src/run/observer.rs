//! The observers' side of the loop: what a trace writer, a samples writer or a recorder is
//! shown, and when.

use feel_fusion::{ImuSample, TimeUs};
use feel_sensors::radar::RadarFrame;
use feel_sensors::uwb::UwbMeasurement;
use feel_sensors::{GroundTruth, Moving, Scene};
use nalgebra::{Matrix2, Point2};

use crate::scenario::Scenario;

/// A failure of an observer: which output and why.
#[derive(Debug, thiserror::Error)]
#[error("{what}: {message}")]
pub struct ObserveError {
    /// The output concerned (a file path or "recording").
    pub what: String,
    /// What went wrong.
    pub message: String,
}

impl ObserveError {
    /// An I/O error on the file at `path`.
    pub fn io(path: &std::path::Path, err: &std::io::Error) -> Self {
        Self {
            what: path.display().to_string(),
            message: err.to_string(),
        }
    }
}

/// One estimator's state as observers see it.
#[derive(Clone, Copy, Debug)]
pub struct EstimateView {
    /// `feel`, `imu_uwb` or `imu_radar`.
    pub name: &'static str,
    /// Estimated position, m.
    pub position_m: Point2<f64>,
    /// Position covariance, m².
    pub covariance_m2: Matrix2<f64>,
    /// Distance to the true position, m.
    pub error_m: f64,
}

/// What observers are shown at 100 Hz.
#[derive(Clone, Copy, Debug)]
pub struct TickView<'a> {
    /// Ground truth at this tick.
    pub truth: &'a GroundTruth,
    /// Every estimator, the primary (ASA-driving) one first.
    pub estimates: &'a [EstimateView],
    /// Heading of the primary estimator (the IMU heading), rad.
    pub heading_est_rad: f64,
    /// Current UWB rate, Hz.
    pub f_uwb_hz: f64,
    /// Current radar rate, Hz.
    pub f_radar_hz: f64,
    /// Current sensing power (IMU + UWB + radar), W.
    pub sensing_power_w: f64,
    /// The radar's latest nearest-obstacle distance, m.
    pub nearest_m: Option<f64>,
    /// People and carts where they are now.
    pub movers: &'a [Moving],
}

/// Something that watches a run: the trace writer, the samples writer, the Rerun recorder.
/// Every method has an empty default, so an observer implements only what it needs.
pub trait Observer {
    /// Once, before the first tick.
    fn start(&mut self, _scenario: &Scenario, _scene: &Scene) -> Result<(), ObserveError> {
        Ok(())
    }
    /// Every IMU sample (1 kHz).
    fn imu(&mut self, _sample: &ImuSample<f64>) -> Result<(), ObserveError> {
        Ok(())
    }
    /// A UWB ranging cycle, when it reaches the fusion core at `t_us`; `truth` is the state at
    /// measurement time.
    fn uwb(
        &mut self,
        _t_us: TimeUs,
        _truth: &GroundTruth,
        _measurement: &UwbMeasurement,
    ) -> Result<(), ObserveError> {
        Ok(())
    }
    /// A radar frame, when it reaches the fusion core at `t_us`; `truth` is the vehicle's
    /// state at measurement time and `radar_pose` the radar's then (position m, boresight
    /// heading rad: the vehicle's pose and the mount as it is), from which its points lie.
    fn radar(
        &mut self,
        _t_us: TimeUs,
        _truth: &GroundTruth,
        _radar_pose: (Point2<f64>, f64),
        _frame: &RadarFrame,
    ) -> Result<(), ObserveError> {
        Ok(())
    }
    /// Every 10 ms of simulated time.
    fn tick(&mut self, _view: &TickView<'_>) -> Result<(), ObserveError> {
        Ok(())
    }
    /// Once, after the last tick: flush and commit outputs.
    fn finish(&mut self) -> Result<(), ObserveError> {
        Ok(())
    }
}
