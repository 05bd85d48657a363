//! The fusion stage alone, on hand-made samples: no world, no physics, no sensor models.
#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use feel_fusion::{AsaParams, EstimatorConfig, EstimatorKind, ImuSample, UwbFix};
use feel_sensors::uwb::UwbMeasurement;
use feel_sim::run::fusion::FusionStage;
use nalgebra::{Point2, Vector2};

const TICK_US: u64 = 1000;

fn imu_at(t_us: u64, gyro_z_radps: f64) -> ImuSample<f64> {
    ImuSample {
        t_us,
        accel_body_mps2: Vector2::zeros(),
        gyro_z_radps,
    }
}

fn stage(kind: EstimatorKind, asa: Option<AsaParams>) -> FusionStage {
    FusionStage::new(
        &[kind],
        &EstimatorConfig::default(),
        (Point2::origin(), 0.0),
        asa,
        (10.0, 130.0),
        0,
    )
    .unwrap()
}

/// Algorithm 1 with the paper's §IV-A parameters, worked by hand: calm periods take UWB
/// 10 → 7 → 6 → 5 Hz and radar 130 → 16 → 8 → 4 Hz; a turn of more than θ' = 10° in one
/// period raises them to γ (7 Hz, 16 Hz).
#[test]
fn asa_commands_follow_algorithm_1_on_a_hand_made_imu_stream() {
    let mut fusion = stage(EstimatorKind::Feel, Some(AsaParams::default()));
    assert_eq!(fusion.rates_hz(), (10.0, 130.0));
    let mut commands = Vec::new();
    for tick in 0..=5000 {
        let t_us = tick * TICK_US;
        // Still for 4 s (the first second calibrates the gyro), then 0.5 rad/s (28.6° a period).
        let gyro = if t_us > 4_000_000 { 0.5 } else { 0.0 };
        fusion.step(&imu_at(t_us, gyro), false);
        if let Some(rates) = fusion.adapt(t_us) {
            commands.push((t_us, rates));
        }
    }
    assert_eq!(
        commands,
        [
            (1_000_000, (7.0, 16.0)),
            (2_000_000, (6.0, 8.0)),
            (3_000_000, (5.0, 4.0)),
            (4_000_000, (5.0, 4.0)),
            (5_000_000, (7.0, 16.0)),
        ]
    );
}

/// A steady UWB fix pulls a standing IMU-UWB filter onto it, and each fix is fused at the first
/// IMU tick after its arrival, reporting its own measurement time (the latency metric's input).
#[test]
fn uwb_fixes_are_fused_at_the_next_tick_and_pull_the_estimate_onto_them() {
    let mut fusion = stage(EstimatorKind::ImuUwb, None);
    let target = Vector2::new(1.0, 0.5);
    let mut fused = Vec::new();
    for tick in 0..=5000 {
        let t_us = tick * TICK_US;
        // A fix measured 3 ms before it arrives, every 100 ms from 1 s (after calibration).
        if t_us >= 1_000_000 && t_us.is_multiple_of(100_000) {
            let fix = UwbFix {
                t_us,
                t_meas_us: t_us - 3000,
                position_m: target,
                velocity_mps: Vector2::zeros(),
                position_var_m2: Vector2::new(0.01, 0.01),
                velocity_var_m2ps2: Vector2::new(0.01, 0.01),
            };
            fusion.on_uwb(&UwbMeasurement {
                ranges: Vec::new(),
                fix: Some(fix),
            });
        }
        fusion.step(&imu_at(t_us, 0.0), false);
        let report = fusion.steps()[0].outcome.unwrap();
        if let Some(meas_us) = report.fused_uwb_meas_us {
            fused.push((t_us, meas_us));
        }
        if t_us < 1_000_000 {
            // Nothing to fuse and nothing moving: the estimate stays at the start.
            assert_eq!(fusion.primary_pose().0, Point2::origin(), "t = {t_us} µs");
        }
    }
    assert_eq!(fused.len(), 41, "one fusion per fix from 1 s to 5 s");
    assert!(fused.iter().all(|&(t, meas)| t - meas == 3000));
    let (position, _) = fusion.primary_pose();
    let error_m = (position.coords - target).norm();
    assert!(
        error_m < 0.02,
        "estimate {position} is {error_m} m off the fix"
    );
}
