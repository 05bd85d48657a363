//! Common random numbers: two runs that differ only in their sensor rates draw the same noise
//! at every instant both sample, so a comparison of rates measures the rates, not two noise
//! realizations (DESIGN.md "Randomness is keyed by what it describes").
#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use std::collections::BTreeMap;
use std::path::Path;

use feel_fusion::TimeUs;
use feel_sensors::GroundTruth;
use feel_sensors::radar::{RadarFrame, RadarPoint};
use feel_sensors::uwb::{AnchorRange, UwbMeasurement};
use feel_sim::run::{ObserveError, Observer, run};
use feel_sim::scenario::{ControlSource, SensorSettings, load_scenario};
use nalgebra::Point2;

/// Per measurement instant, µs: the UWB ranges and the radar points.
#[derive(Default)]
struct ByInstant {
    ranges: BTreeMap<TimeUs, Vec<AnchorRange>>,
    points: BTreeMap<TimeUs, Vec<RadarPoint>>,
}

impl Observer for ByInstant {
    fn uwb(&mut self, _: TimeUs, at: &GroundTruth, m: &UwbMeasurement) -> Result<(), ObserveError> {
        self.ranges.insert(at.t_us, m.ranges.clone());
        Ok(())
    }
    fn radar(
        &mut self,
        _: TimeUs,
        at: &GroundTruth,
        _: (Point2<f64>, f64),
        f: &RadarFrame,
    ) -> Result<(), ObserveError> {
        self.points.insert(at.t_us, f.points.clone());
        Ok(())
    }
}

fn run_at(uwb_rate_hz: f64, radar_rate_hz: f64) -> ByInstant {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/e2-race-high.ron");
    let mut scenario = load_scenario(&path).unwrap();
    // Both runs drive the same path (steering by the truth), so only the rates differ.
    scenario.control = ControlSource::Truth;
    scenario.asa = None;
    scenario.sensors = SensorSettings {
        uwb_rate_hz,
        radar_rate_hz,
    };
    let mut seen = ByInstant::default();
    run(&scenario, &mut [&mut seen]).unwrap();
    seen
}

/// The instants both maps hold, and how many of them hold the same value.
fn shared<T: PartialEq>(a: &BTreeMap<TimeUs, T>, b: &BTreeMap<TimeUs, T>) -> (usize, usize) {
    let common: Vec<&TimeUs> = a.keys().filter(|t| b.contains_key(t)).collect();
    let same = common.iter().filter(|t| a[**t] == b[**t]).count();
    (common.len(), same)
}

#[test]
fn runs_at_different_rates_draw_the_same_noise_at_every_shared_instant() {
    let fast = run_at(10.0, 130.0);
    let slow = run_at(5.0, 26.0);
    let (ranges_shared, ranges_same) = shared(&fast.ranges, &slow.ranges);
    let (points_shared, points_same) = shared(&fast.points, &slow.points);
    // 5 Hz is every other 10 Hz cycle: the slow run's UWB instants are all shared (about
    // 5 per second over the ≈ 13 s lap); 26 Hz frames fall on the 1 ms ticks of 130 Hz
    // frames often (both clocks are quantized to the tick).
    assert_eq!(ranges_shared, slow.ranges.len());
    assert!(ranges_shared >= 60, "{ranges_shared} shared UWB instants");
    assert!(points_shared >= 40, "{points_shared} shared radar instants");
    assert_eq!(
        ranges_same, ranges_shared,
        "UWB ranges differ at a shared instant"
    );
    assert_eq!(
        points_same, points_shared,
        "radar points differ at a shared instant"
    );
}
