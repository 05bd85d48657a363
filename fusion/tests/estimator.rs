//! Behaviour of the estimators against independently derived numbers: exact measurements
//! converge, the error variance matches the discrete Riccati solution, calibration removes the
//! biases, bad samples are rejected, f32 agrees with f64.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]

mod common;

use common::{Circle, Noise, fix, imu, lit, v2};
use feel_fusion::{
    EkfParams, Estimator, EstimatorConfig, EstimatorKind, FusionError, MeasurementPolicy,
    ProcessNoise, StepReport,
};
use nalgebra::{RealField, Vector2};

fn config<T: RealField + Copy>(calibration_samples: u32) -> EstimatorConfig<T> {
    EstimatorConfig {
        calibration_samples,
        ..EstimatorConfig::default()
    }
}

/// Circle track, exact IMU, exact UWB (10 Hz) and radar (125 Hz) fixes; the estimator starts
/// 0.5 m off and at rest while the truth moves at 1 m/s. After 20 s every kind is on the truth
/// to rounding and the per-step discretisation (μm); FEEL's carried fixes move with the
/// predicted motion, so they stay exact between their own samples.
#[test]
fn exact_measurements_converge_to_truth() {
    for kind in EstimatorKind::ALL {
        let (p0, _, h0) = Circle::at(0.0);
        let mut est =
            Estimator::<f64>::new(kind, &config(0), v2(p0[0] + 0.3, p0[1] - 0.4), h0).unwrap();
        let mut first_err = None;
        for k in 0..=20_000u64 {
            let t_us = k * 1000;
            let (p, v, _) = Circle::at(t_us as f64 * 1e-6);
            if k > 0 && k % 100 == 0 {
                est.push_uwb(&fix(t_us, p, v, 1e-3, 1e-3));
            }
            if k > 0 && k % 8 == 0 {
                est.push_radar(&fix(t_us, p, v, 1e-3, 1e-3));
            }
            est.on_imu(&Circle::imu(t_us)).unwrap();
            let err = (est.position_m() - Vector2::from(p)).norm();
            first_err.get_or_insert(err);
        }
        let (p, v, h) = Circle::at(20.0);
        let pos_err = (est.position_m() - Vector2::from(p)).norm();
        let vel_err = (est.velocity_mps() - Vector2::from(v)).norm();
        assert!(first_err.unwrap() > 0.49, "{kind:?} starts off the truth");
        assert!(pos_err < 1e-6, "{kind:?}: position error {pos_err} m");
        assert!(vel_err < 1e-5, "{kind:?}: velocity error {vel_err} m/s");
        assert!((est.heading_rad() - h).abs() < 1e-9, "{kind:?}: heading");
    }
}

/// Steady-state posterior covariance of one axis ([p, v], F = [[1, dt], [0, 1]], H = I,
/// Q = diag(qp, qv), R = diag(rp, rv)) by iterating the discrete Riccati recursion in plain
/// 2×2 arithmetic (independent of the crate's matrix code).
fn riccati_axis(dt: f64, qp: f64, qv: f64, rp: f64, rv: f64) -> [[f64; 2]; 2] {
    let mut p = [[1.0, 0.0], [0.0, 1.0]];
    for _ in 0..200_000 {
        // P⁻ = F P Fᵀ + Q
        let a = p[0][0] + 2.0 * dt * p[0][1] + dt * dt * p[1][1] + qp;
        let b = p[0][1] + dt * p[1][1];
        let d = p[1][1] + qv;
        // P = P⁻ − P⁻ (P⁻ + R)⁻¹ P⁻
        let (sa, sb, sd) = (a + rp, b, d + rv);
        let det = sa * sd - sb * sb;
        let (ia, ib, id) = (sd / det, -sb / det, sa / det);
        // M = P⁻ S⁻¹
        let m00 = a * ia + b * ib;
        let m01 = a * ib + b * id;
        let m10 = b * ia + d * ib;
        let m11 = b * ib + d * id;
        p = [
            [a - (m00 * a + m01 * b), b - (m00 * b + m01 * d)],
            [b - (m10 * a + m11 * b), d - (m10 * b + m11 * d)],
        ];
    }
    p
}

/// A constant-velocity track (driven by the white process noise the filter assumes) with noisy
/// position and velocity fixes at every IMU tick: the measured error variance is within 20 % of
/// the Riccati steady state, and the filter's own P equals it.
#[test]
fn error_variance_matches_riccati_steady_state() {
    let (qp, qv, rp, rv): (f64, f64, f64, f64) = (1e-7, 1e-6, 1e-2, 1e-1);
    let dt = 1e-3;
    let params = EkfParams {
        q_diag: [qp, qp, qv, qv].into(),
        process_noise: ProcessNoise::State,
        measurement: MeasurementPolicy::Fresh,
        ..EkfParams::default()
    };
    let cfg = EstimatorConfig {
        ekf: params,
        calibration_samples: 0,
        ..EstimatorConfig::default()
    };
    let mut est = Estimator::new(EstimatorKind::ImuUwb, &cfg, v2(0.0, 0.0), 0.0).unwrap();
    let mut noise = Noise::new(7);
    let mut truth = [0.0, 0.0, 0.3, -0.2];
    let (burn_in, steps) = (20_000u64, 400_000u64);
    let (mut sum_xx, mut sum_vv, mut n) = (0.0, 0.0, 0.0);
    est.on_imu(&imu(0, 0.0, 0.0, 0.0)).unwrap();
    for k in 1..=steps {
        truth[0] += dt * truth[2] + qp.sqrt() * noise.normal();
        truth[1] += dt * truth[3] + qp.sqrt() * noise.normal();
        truth[2] += qv.sqrt() * noise.normal();
        truth[3] += qv.sqrt() * noise.normal();
        let p = [
            truth[0] + rp.sqrt() * noise.normal(),
            truth[1] + rp.sqrt() * noise.normal(),
        ];
        let v = [
            truth[2] + rv.sqrt() * noise.normal(),
            truth[3] + rv.sqrt() * noise.normal(),
        ];
        est.push_uwb(&fix(k * 1000, p, v, rp, rv));
        est.on_imu(&imu(k * 1000, 0.0, 0.0, 0.0)).unwrap();
        if k > burn_in {
            let e = est.position_m() - Vector2::new(truth[0], truth[1]);
            let ev = est.velocity_mps() - Vector2::new(truth[2], truth[3]);
            sum_xx += e.norm_squared() / 2.0;
            sum_vv += ev.norm_squared() / 2.0;
            n += 1.0;
        }
    }
    let ric = riccati_axis(dt, qp, qv, rp, rv);
    let (var_x, var_v) = (sum_xx / n, sum_vv / n);
    let p = est.state_covariance();
    assert!(
        (p[(0, 0)] / ric[0][0] - 1.0).abs() < 1e-6,
        "P_xx {} vs {}",
        p[(0, 0)],
        ric[0][0]
    );
    assert!((p[(3, 3)] / ric[1][1] - 1.0).abs() < 1e-6, "P_vv");
    assert!(
        (var_x / ric[0][0] - 1.0).abs() < 0.2,
        "var x {var_x} vs {}",
        ric[0][0]
    );
    assert!(
        (var_v / ric[1][1] - 1.0).abs() < 0.2,
        "var v {var_v} vs {}",
        ric[1][1]
    );
}

/// Biases averaged at rest are removed: after calibration at heading 0.3 rad a constant forward
/// acceleration a = 0.5 m/s² for 2 s (IMU periods of 1 and 2 ms mixed) moves the vehicle exactly
/// ½ a t² along the heading (B's kinematics are exact for constant acceleration), and the heading
/// stays put. Uncorrected, the 0.02 rad/s gyro bias alone would turn it by 0.04 rad.
#[test]
fn calibration_removes_biases_and_dt_comes_from_timestamps() {
    let (bg, ba) = (0.02, [0.3, -0.2]);
    let h0 = 0.3;
    let mut est =
        Estimator::<f64>::new(EstimatorKind::Feel, &config(1000), v2(1.0, 2.0), h0).unwrap();
    let mut noise = Noise::new(3);
    let mut t_us = 0;
    for _ in 0..1000 {
        assert!(!est.is_calibrated());
        // Zero-mean dither (±1e-3) to show the mean, not one sample, is taken.
        let d = (noise.uniform() - 0.5) * 2e-3;
        est.push_uwb(&fix(t_us, [9.0, 9.0], [0.0, 0.0], 1e-3, 1e-3));
        let r = est
            .on_imu(&imu(t_us, ba[0] + d, ba[1] - d, bg + d))
            .unwrap();
        assert_eq!(r, StepReport::default(), "nothing fused during calibration");
        t_us += 1000;
    }
    assert!(est.is_calibrated());
    assert!((est.gyro_bias_radps() - bg).abs() < 1e-4);
    assert_eq!(est.position_m(), v2(1.0, 2.0));
    let a = 0.5;
    let t_start = t_us - 1000;
    let mut k = 0;
    while t_us - t_start < 2_000_000 {
        t_us += if k % 3 == 0 { 2000 } else { 1000 };
        k += 1;
        est.on_imu(&imu(t_us, ba[0] + a, ba[1], bg)).unwrap();
    }
    let t = (t_us - t_start) as f64 * 1e-6;
    let gb_err = est.gyro_bias_radps() - bg;
    let s = 0.5 * a * t * t;
    let expect = v2::<f64>(1.0 + s * h0.cos(), 2.0 + s * h0.sin());
    // Residual bias from the dither mean (|mean| ≲ 1e-4) bounds the error.
    let err = (est.position_m() - expect).norm();
    assert!(
        err < 1e-3,
        "position error {err} m (bias residual {gb_err})"
    );
    assert!((est.heading_rad() - h0).abs() < 2e-4);
    assert!((est.velocity_mps().norm() - a * t).abs() < 1e-3);
}

#[test]
fn kinds_fuse_their_own_sensors_and_report_measurement_times() {
    let expect = [
        (EstimatorKind::Feel, Some(900), Some(950)),
        (EstimatorKind::ImuUwb, Some(900), None),
        (EstimatorKind::ImuRadar, None, Some(950)),
        (EstimatorKind::FeelAdaptive, Some(900), Some(950)),
    ];
    for (kind, u, r) in expect {
        let mut est = Estimator::<f64>::new(kind, &config(0), v2(0.0, 0.0), 0.0).unwrap();
        est.on_imu(&imu(0, 0.0, 0.0, 0.0)).unwrap();
        let mut fu = fix(1000, [0.1, 0.0], [0.0, 0.0], 1e-2, 1e-2);
        fu.t_meas_us = 900;
        let mut fr = fix(1000, [0.1, 0.0], [0.0, 0.0], 1e-2, 1e-2);
        fr.t_meas_us = 950;
        est.push_uwb(&fu);
        est.push_radar(&fr);
        let rep = est.on_imu(&imu(1000, 0.0, 0.0, 0.0)).unwrap();
        assert_eq!(rep.fused_uwb_meas_us, u, "{kind:?}");
        assert_eq!(rep.fused_radar_meas_us, r, "{kind:?}");
        assert!(est.position_m().x > 0.0, "{kind:?} moved toward the fix");
        // Carried fixes are not reported again.
        let rep = est.on_imu(&imu(2000, 0.0, 0.0, 0.0)).unwrap();
        assert_eq!(rep, StepReport::default());
    }
}

#[test]
fn non_finite_and_out_of_order_samples_are_rejected() {
    let mut est =
        Estimator::<f64>::new(EstimatorKind::Feel, &config(0), v2(1.0, 1.0), 0.0).unwrap();
    est.on_imu(&imu(0, 0.0, 0.0, 0.0)).unwrap();
    est.on_imu(&imu(1000, 0.1, 0.0, 0.01)).unwrap();
    let before = (est.position_m(), est.velocity_mps(), est.heading_rad());
    for bad in [
        imu(2000, f64::NAN, 0.0, 0.0),
        imu(2000, 0.0, f64::INFINITY, 0.0),
        imu(2000, 0.0, 0.0, f64::NEG_INFINITY),
    ] {
        assert_eq!(est.on_imu(&bad), Err(FusionError::NonFiniteInput));
    }
    assert_eq!(
        est.on_imu(&imu(1000, 0.0, 0.0, 0.0)),
        Err(FusionError::TimeNotIncreasing {
            previous_us: 1000,
            t_us: 1000
        })
    );
    assert_eq!(
        before,
        (est.position_m(), est.velocity_mps(), est.heading_rad())
    );
    est.push_uwb(&fix(2000, [f64::NAN, 0.0], [0.0, 0.0], 1e-2, 1e-2));
    est.push_radar(&fix(2000, [1.0, 1.0], [0.0, 0.0], f64::INFINITY, 1e-2));
    est.push_radar(&fix(2000, [1.0, 1.0], [0.0, 0.0], -1.0, 1e-2));
    assert_eq!(est.rejected_fixes(), 3);
    let rep = est.on_imu(&imu(2000, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(rep, StepReport::default());
    assert!(est.position_m().iter().all(|v| v.is_finite()));
    assert!(est.state_covariance().iter().all(|v| v.is_finite()));
    // Still works afterwards.
    est.push_uwb(&fix(3000, [1.5, 1.0], [0.0, 0.0], 1e-2, 1e-2));
    assert!(
        est.on_imu(&imu(3000, 0.0, 0.0, 0.0))
            .unwrap()
            .fused_uwb_meas_us
            .is_some()
    );
}

#[test]
fn invalid_configuration_is_an_error() {
    let mut cfg = config::<f64>(0);
    cfg.ekf.beta[0] = -0.1;
    let e = Estimator::new(EstimatorKind::Feel, &cfg, v2(0.0, 0.0), 0.0).unwrap_err();
    assert!(matches!(
        e,
        FusionError::InvalidParameter {
            field: "ekf.beta",
            ..
        }
    ));
    assert!(e.to_string().contains("ekf.beta = -0.1"));
    let e = Estimator::new(EstimatorKind::Feel, &config(0), v2(f64::NAN, 0.0), 0.0);
    assert!(e.is_err());
    let e = Estimator::new(EstimatorKind::Feel, &config(0), v2(0.0, 0.0), f64::INFINITY);
    assert!(e.is_err());
}

/// Runs the noisy circle (σ = 5 cm UWB at 10 Hz, 2 cm radar at 125 Hz, noisy IMU) for 20 s
/// and returns every tick's position.
fn noisy_circle<T: RealField + Copy>(kind: EstimatorKind) -> Result<Vec<[f64; 2]>, FusionError> {
    let mut noise = Noise::new(11);
    let (p0, _, h0) = Circle::at(0.0);
    let mut est = Estimator::<T>::new(kind, &config(0), v2(p0[0], p0[1]), lit(h0))?;
    let mut out = Vec::new();
    for k in 0..20_000u64 {
        let t_us = k * 1000;
        let (p, v, _) = Circle::at(t_us as f64 * 1e-6);
        let mut noisy = |sigma: f64, x: [f64; 2]| {
            [x[0] + sigma * noise.normal(), x[1] + sigma * noise.normal()]
        };
        if k > 0 && k % 100 == 0 {
            est.push_uwb(&fix(t_us, noisy(0.05, p), noisy(0.05, v), 2.5e-3, 2.5e-3));
        }
        if k > 0 && k % 8 == 0 {
            est.push_radar(&fix(t_us, noisy(0.02, p), noisy(0.05, v), 4e-4, 2.5e-3));
        }
        let s = Circle::imu::<f64>(t_us);
        let a = s.accel_body_mps2;
        let sample = imu(
            t_us,
            a.x + 0.05 * noise.normal(),
            a.y + 0.05 * noise.normal(),
            s.gyro_z_radps + 0.002 * noise.normal(),
        );
        est.on_imu(&sample)?;
        let pos = est.position_m();
        out.push([
            pos.x.to_subset().unwrap_or(f64::NAN),
            pos.y.to_subset().unwrap_or(f64::NAN),
        ]);
    }
    Ok(out)
}

/// f32 (the MCU) against f64 on the same 20 s input stream. Expected size: one f32 ulp of the
/// heading (≈13 rad after 20 s) is 9.5e-7 rad; half-ulp rounding over N = 20 000 additions
/// random-walks to ≈ 0.5·ulp·√N ≈ 7e-5 rad, i.e. ≈ 1e-4 m of along-track displacement at the
/// 2 m radius before the fixes pull it back; positions (≈7 m, ulp 4.8e-7 m) add ulps per tick
/// that the filter does not amplify (|I − K| ≤ 1). Measured: ≤ 2.7e-5 m. Bound: 2e-4 m.
#[test]
fn f32_agrees_with_f64() {
    for kind in EstimatorKind::ALL {
        let a = noisy_circle::<f64>(kind).unwrap();
        let b = noisy_circle::<f32>(kind).unwrap();
        let max = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max);
        assert!(max < 2e-4, "{kind:?}: f32 and f64 differ by {max} m");
    }
}

/// RMS over `runs` gyros of the heading error after a 1 s calibration at rest and then
/// `turn_s` s at 1 rad/s and `still_s` s at rest, beside the estimator's `heading_sigma_rad`
/// (the mean over the runs). Each gyro has a bias, a scale error uniform in ±3 % and white
/// noise of the MPU6050's 0.005 °/s/√Hz (σ = density·√f_s per 1 kHz sample).
fn heading_error_rms(runs: u64, turn_s: f64, still_s: f64) -> (f64, f64) {
    let density = 0.005f64.to_radians();
    let sample_sigma = density * 1000f64.sqrt();
    let (mut sum2, mut sigma_sum) = (0.0, 0.0);
    for run in 0..runs {
        let mut noise = Noise::new(100 + run);
        let bias = 0.02 * (2.0 * noise.uniform() - 1.0);
        let scale = 1.0 + 0.03 * (2.0 * noise.uniform() - 1.0);
        let mut est =
            Estimator::new(EstimatorKind::ImuUwb, &config(1000), v2(0.0, 0.0), 0.0).unwrap();
        let (cal, turn, still) = (1000u64, (turn_s * 1000.0) as u64, (still_s * 1000.0) as u64);
        let mut truth = 0.0;
        for k in 0..cal + turn + still {
            let rate = if (cal..cal + turn).contains(&k) {
                1.0
            } else {
                0.0
            };
            if k >= cal {
                truth += rate * 1e-3;
            }
            let gyro = scale * rate + bias + sample_sigma * noise.normal();
            est.on_imu(&imu((k + 1) * 1000, 0.0, 0.0, gyro)).unwrap();
        }
        sum2 += (est.heading_rad() - truth).powi(2);
        sigma_sum += est.heading_sigma_rad();
    }
    ((sum2 / runs as f64).sqrt(), sigma_sum / runs as f64)
}

#[test]
fn heading_sigma_matches_the_spread_of_gyro_headings() {
    // Turning: the scale error dominates (σ ≈ 0.0173 · 5 rad).
    let (rms, sigma) = heading_error_rms(300, 5.0, 0.0);
    eprintln!("after 5 rad of turn: RMS {rms} rad, σ {sigma} rad");
    assert!((sigma / rms - 1.0).abs() < 0.15, "{sigma} vs {rms}");
    // At rest: angle random walk and the calibration's residual bias, σ ≈ N·√(t + t²/T_cal).
    let (rms, sigma) = heading_error_rms(200, 0.0, 60.0);
    eprintln!("after 60 s at rest: RMS {rms} rad, σ {sigma} rad");
    assert!((sigma / rms - 1.0).abs() < 0.15, "{sigma} vs {rms}");
}
