//! The first stage: where samples come from. A [`Source`] yields, tick by tick, the IMU sample
//! and the UWB and radar samples that have reached the fusion core, each with the instant it
//! was measured and the instant it arrived; it takes back the rates ASA commands. Radar
//! samples are point clouds, as a real AWR1843 reports them: their localization belongs to
//! the fusion stage, so it runs alike on simulated and recorded clouds. The
//! simulated world ([`super::simulated::SimulatedSource`]) is one source; a recorded capture
//! is another.

use feel_fusion::{ImuSample, TimeUs};
use feel_sensors::radar::{MountPose, RadarCloud, RadarFrame};
use feel_sensors::uwb::UwbMeasurement;
use feel_sensors::{GroundTruth, Moving, Scene};
use nalgebra::Point2;

use super::profile::Profiler;
use super::summary::SafetySummary;

/// A sample that has reached the fusion core.
#[derive(Clone, Debug)]
pub struct Arrival<T> {
    /// When it reached the fusion core, µs.
    pub arrival_us: TimeUs,
    /// Ground truth at the instant it was measured (`truth.t_us`).
    pub truth: GroundTruth,
    /// The sample.
    pub sample: T,
}

/// A radar sample as it reaches the fusion core: a point cloud for the fusion stage to
/// localize (the simulated radar, a recorded `.dat` stream), or a frame localized already (a
/// recorded `radar.csv`, whose clouds are not in the sensor frame).
#[derive(Clone, Debug)]
pub enum RadarInput {
    /// The points as the radar reports them (sensor frame).
    Cloud(RadarCloud),
    /// The radar's localization as recorded (boxed: a frame is several times a cloud's size,
    /// and clouds are the common case).
    Localized(Box<RadarFrame>),
}

/// One tick of a source: the state of the world and the IMU sample taken at it.
#[derive(Clone, Copy, Debug)]
pub struct Now {
    /// Ground truth at this tick.
    pub truth: GroundTruth,
    /// The IMU sample of this tick.
    pub imu: ImuSample<f64>,
}

/// Where the loop's samples come from.
pub trait Source {
    /// Moves to `t_us` (one tick on from the last call) and returns the truth and the IMU
    /// sample there. `control_pose` (position m, heading rad) is what the vehicle steers by,
    /// `None` for ground truth.
    fn advance(
        &mut self,
        t_us: TimeUs,
        control_pose: Option<(Point2<f64>, f64)>,
        profiler: &mut Profiler<'_>,
    ) -> Now;
    /// The next UWB cycle that has arrived by `t_us`, oldest first.
    fn next_uwb(&mut self, t_us: TimeUs) -> Option<Arrival<UwbMeasurement>>;
    /// The next radar sample that has arrived by `t_us`, oldest first (the fusion stage
    /// localizes a cloud).
    fn next_radar(&mut self, t_us: TimeUs) -> Option<Arrival<RadarInput>>;
    /// Takes the UWB and radar samples due at `t_us`, after the fusion step of that tick.
    fn sample(&mut self, t_us: TimeUs, profiler: &mut Profiler<'_>);
    /// ASA's rate command: the UWB and radar rates from now on, Hz.
    fn set_rates(&mut self, uwb_hz: f64, radar_hz: f64);
    /// Whether the source has nothing more to give (the vehicle stopped at its track's end).
    fn finished(&self) -> bool;
    /// What the sensors see (the room as built; for a capture, its map).
    fn scene(&self) -> &Scene;
    /// The radar's pose on the vehicle as it is: the installed one of a simulated site, the
    /// calibrated one of a capture (the only one known). Places the reported points in the
    /// world for the outputs.
    fn radar_mount(&self) -> MountPose;
    /// Collisions of the vehicle so far.
    fn collisions(&self) -> u32;
    /// The people and carts in the world now, as the sensors see them (empty: none, or a
    /// capture, which has no ground truth of them).
    fn movers(&self) -> &[Moving];
    /// What the vehicle's safety field did so far (`None`: it has none).
    fn safety(&self) -> Option<SafetySummary>;
    /// Whether [`Now::truth`] and [`Arrival::truth`] are ground truth (`false`: a capture
    /// without it; the truth fields are then not a-number and nothing is scored against them).
    fn has_truth(&self) -> bool {
        true
    }
}
