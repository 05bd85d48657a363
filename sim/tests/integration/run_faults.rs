//! Faults a scenario injects, each against the same run without it: the per-sensor RNG streams
//! make the two runs draw identical noise, so the fault's effect is isolated exactly.
#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use std::path::Path;

use feel_fusion::{ImuSample, TimeUs};
use feel_sensors::GroundTruth;
use feel_sensors::radar::RadarFrame;
use feel_sensors::uwb::UwbMeasurement;
use feel_sim::run::{ObserveError, Observer, run};
use feel_sim::{Fault, RunSummary, Scenario, load_scenario};
use nalgebra::Point2;

fn base() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/e1-straight-high.ron");
    load_scenario(&path).unwrap()
}

/// Everything the sensors delivered: IMU samples, UWB ranges (t_meas, anchor, range) and radar
/// frame measurement times.
#[derive(Default)]
struct Delivered {
    imu: Vec<ImuSample<f64>>,
    ranges: Vec<(TimeUs, usize, f64)>,
    radar_meas_us: Vec<TimeUs>,
}

impl Observer for Delivered {
    fn imu(&mut self, s: &ImuSample<f64>) -> Result<(), ObserveError> {
        self.imu.push(*s);
        Ok(())
    }
    fn uwb(&mut self, _: TimeUs, at: &GroundTruth, m: &UwbMeasurement) -> Result<(), ObserveError> {
        self.ranges
            .extend(m.ranges.iter().map(|r| (at.t_us, r.anchor, r.range_m)));
        Ok(())
    }
    fn radar(
        &mut self,
        _: TimeUs,
        at: &GroundTruth,
        _: (Point2<f64>, f64),
        _: &RadarFrame,
    ) -> Result<(), ObserveError> {
        self.radar_meas_us.push(at.t_us);
        Ok(())
    }
}

fn run_with(faults: Vec<Fault>) -> (RunSummary, Delivered) {
    let mut s = base();
    s.faults = faults;
    let mut d = Delivered::default();
    let outcome = run(&s, &mut [&mut d]).unwrap();
    assert!(outcome.failure.is_none(), "{:?}", outcome.failure);
    (outcome.summary, d)
}

const WINDOW_US: (TimeUs, TimeUs) = (3_000_000, 6_000_000);

fn in_window(t_us: TimeUs) -> bool {
    t_us >= WINDOW_US.0 && t_us < WINDOW_US.1
}

#[test]
fn anchor_outage_silences_that_anchor_only_during_the_outage() {
    let (summary, d) = run_with(vec![Fault::AnchorOutage {
        anchor: 1,
        from_s: 3.0,
        to_s: 6.0,
    }]);
    let (_, clean) = run_with(vec![]);
    assert_eq!(
        summary.faults,
        ["AnchorOutage(anchor: 1, from_s: 3, to_s: 6)"]
    );
    let anchor1 = |d: &Delivered, inside: bool| {
        d.ranges
            .iter()
            .filter(|&&(t, a, _)| a == 1 && in_window(t) == inside)
            .count()
    };
    assert_eq!(anchor1(&d, true), 0);
    assert!(
        anchor1(&clean, true) >= 25,
        "10 Hz over 3 s, a few LOS dropouts at most"
    );
    assert_eq!(anchor1(&d, false), anchor1(&clean, false));
    // The other anchors' ranges are untouched, to the bit.
    let others = |d: &Delivered| -> Vec<(TimeUs, usize, f64)> {
        d.ranges
            .iter()
            .copied()
            .filter(|&(_, a, _)| a != 1)
            .collect()
    };
    assert_eq!(others(&d), others(&clean));
}

#[test]
fn nlos_burst_lengthens_that_anchors_ranges_by_its_bias() {
    let bias_m = 0.8;
    let (summary, d) = run_with(vec![Fault::NlosBurst {
        anchor: 2,
        from_s: 3.0,
        to_s: 6.0,
        bias_m,
    }]);
    let (_, clean) = run_with(vec![]);
    assert_eq!(summary.faults.len(), 1);
    assert_eq!(d.ranges.len(), clean.ranges.len());
    // One DW1000 timestamp tick of range, m (c / (128 · 499.2 MHz)).
    let quantum_m = 299_792_458.0 / (128.0 * 499.2e6);
    let mut shifted = 0;
    for (&(t, a, r), &(t0, a0, r0)) in d.ranges.iter().zip(&clean.ranges) {
        assert_eq!((t, a), (t0, a0));
        if a == 2 && in_window(t) {
            assert!((r - r0 - bias_m).abs() <= quantum_m, "t {t}: {r} vs {r0}");
            shifted += 1;
        } else {
            assert_eq!(r, r0, "t {t} anchor {a}");
        }
    }
    assert!(shifted >= 25);
}

#[test]
fn radar_blind_delivers_no_frames_during_the_window() {
    let (summary, d) = run_with(vec![Fault::RadarBlind {
        from_s: 3.0,
        to_s: 6.0,
    }]);
    let (clean_summary, clean) = run_with(vec![]);
    assert!(d.radar_meas_us.iter().all(|&t| !in_window(t)));
    // 130 Hz over the 3 s window: 390 frames fewer.
    let missing = clean.radar_meas_us.len() - d.radar_meas_us.len();
    assert!((389..=391).contains(&missing), "{missing} frames missing");
    assert_eq!(
        summary.samples.radar + missing as u64,
        clean_summary.samples.radar
    );
    // The run goes on: the track is completed on the IMU and UWB alone through the window.
    assert!(summary.track_completed);
}

#[test]
fn imu_bias_step_offsets_the_samples_from_its_time_on() {
    let (accel, gyro_dps) = ((0.3, -0.2), 0.5);
    let (summary, d) = run_with(vec![Fault::ImuBiasStep {
        at_s: 4.0,
        accel_mps2: accel,
        gyro_dps,
    }]);
    let (_, clean) = run_with(vec![]);
    assert_eq!(summary.faults.len(), 1);
    // One LSB at ±2 g and ±250 °/s (MPU6050 datasheet: 16384 LSB/g, 131 LSB/(°/s)).
    let accel_lsb = 9.80665 / 16384.0;
    let gyro_lsb = (1.0_f64 / 131.0).to_radians();
    for (s, s0) in d.imu.iter().zip(&clean.imu) {
        if s.t_us < 4_000_000 {
            assert_eq!(s, s0);
        } else if s.t_us > 4_100_000 {
            // Past the DLPF's settling (a few ms at DLPF_CFG 2), the difference is the step.
            let dx = s.accel_body_mps2.x - s0.accel_body_mps2.x;
            let dy = s.accel_body_mps2.y - s0.accel_body_mps2.y;
            let dg = s.gyro_z_radps - s0.gyro_z_radps;
            assert!(
                (dx - accel.0).abs() <= 1.01 * accel_lsb,
                "t {}: dx {dx}",
                s.t_us
            );
            assert!(
                (dy - accel.1).abs() <= 1.01 * accel_lsb,
                "t {}: dy {dy}",
                s.t_us
            );
            assert!(
                (dg - gyro_dps.to_radians()).abs() <= 1.01 * gyro_lsb,
                "t {}: dg {dg}",
                s.t_us
            );
        }
    }
}
