//! The runner's events as a Rerun recording: an [`Observer`] over [`Recorder`]. Poses and
//! plots at the runner's 100 Hz observer rate, UWB and radar on their own sample events.

use feel_fusion::TimeUs;
use feel_sensors::radar::RadarFrame;
use feel_sensors::uwb::UwbMeasurement;
use feel_sensors::{GroundTruth, Scene};
use nalgebra::Point2;

use super::record::{RadarPointView, RangeView, RecordError, Recorder};
use crate::run::{ObserveError, Observer, TickView};
use crate::scenario::Scenario;
use crate::vehicle::VehicleParams;

/// Streams a run to a [`Recorder`] (a file, a spawned viewer or a running one).
pub struct RecordingObserver {
    recorder: Recorder,
    footprint_m: (f64, f64),
    points: Vec<RadarPointView>,
}

impl RecordingObserver {
    /// Records into `recorder`.
    pub fn new(recorder: Recorder) -> Self {
        let vehicle = VehicleParams::default();
        Self {
            recorder,
            footprint_m: (vehicle.length_m, vehicle.width_m),
            points: Vec::new(),
        }
    }
}

#[allow(clippy::needless_pass_by_value, reason = "used as map_err(observe)")]
fn observe(err: RecordError) -> ObserveError {
    ObserveError {
        what: "recording".into(),
        message: err.to_string(),
    }
}

fn point(v: nalgebra::Vector2<f64>) -> Point2<f64> {
    Point2::new(v.x, v.y)
}

impl Observer for RecordingObserver {
    fn start(&mut self, scenario: &Scenario, scene: &Scene) -> Result<(), ObserveError> {
        let mut track = scenario.track.polyline();
        if scenario.track.is_closed()
            && let Some(&first) = track.first()
        {
            track.push(first);
        }
        self.recorder
            .log_static_world(
                scene,
                &scenario.site.built.anchors,
                &track,
                scenario.site.built.size_m,
            )
            .map_err(observe)?;
        let unmapped: Vec<Point2<f64>> =
            scenario.site.built.unmapped.iter().map(|o| o.at).collect();
        self.recorder
            .log_static_map(&scenario.site.map.scene(), &unmapped)
            .map_err(observe)?;
        let routes: Vec<_> = scenario
            .movers()
            .iter()
            .map(|m| m.route.walked_line())
            .collect();
        self.recorder.log_mover_routes(&routes).map_err(observe)
    }

    fn uwb(
        &mut self,
        t_us: TimeUs,
        truth: &GroundTruth,
        measurement: &UwbMeasurement,
    ) -> Result<(), ObserveError> {
        self.recorder.set_time(t_us);
        let ranges: Vec<RangeView> = measurement
            .ranges
            .iter()
            .map(|r| RangeView {
                anchor: r.anchor,
                range_m: r.range_m,
                nlos: r.nlos,
            })
            .collect();
        let fix = measurement.fix.map(|f| point(f.position_m));
        self.recorder
            .log_uwb(truth.position_m, fix, &ranges)
            .map_err(observe)
    }

    fn radar(
        &mut self,
        t_us: TimeUs,
        _truth: &GroundTruth,
        (radar_position, radar_heading): (Point2<f64>, f64),
        frame: &RadarFrame,
    ) -> Result<(), ObserveError> {
        self.recorder.set_time(t_us);
        self.points.clear();
        self.points
            .extend(frame.points.iter().map(|p| RadarPointView {
                position_m: Point2::new(
                    p.range_m * p.azimuth_rad.cos(),
                    p.range_m * p.azimuth_rad.sin(),
                ),
                radial_mps: p.radial_mps,
                snr_db: p.snr_db(),
                ghost: p.ghost,
            }));
        let fix = frame.fix.map(|f| point(f.position_m));
        self.recorder
            .log_radar(
                radar_position,
                radar_heading,
                &self.points,
                fix,
                frame.match_summary.map(|m| (m.paired, m.needed)),
            )
            .map_err(observe)
    }

    fn tick(&mut self, view: &TickView<'_>) -> Result<(), ObserveError> {
        self.recorder.set_time(view.truth.t_us);
        self.recorder
            .log_truth(view.truth, self.footprint_m)
            .map_err(observe)?;
        if !view.movers.is_empty() {
            self.recorder.log_movers(view.movers).map_err(observe)?;
        }
        let mut errors = Vec::with_capacity(view.estimates.len());
        for e in view.estimates {
            self.recorder
                .log_estimate(e.name, e.position_m, e.covariance_m2)
                .map_err(observe)?;
            errors.push((e.name, e.error_m));
        }
        self.recorder
            .log_scalars(
                &errors,
                view.f_uwb_hz,
                view.f_radar_hz,
                view.sensing_power_w,
                view.nearest_m,
            )
            .map_err(observe)
    }

    fn finish(&mut self) -> Result<(), ObserveError> {
        self.recorder.flush().map_err(observe)
    }
}
