//! `FeelAdaptive` against closed forms: one update equals the information-form fusion of the
//! prediction and both fixes; variances in the ratio the paper's α/β imply reproduce the paper's
//! FEEL exactly; a degenerate radar axis carrying a bias leaves FEEL with (1 − α) of the bias and
//! `FeelAdaptive` with σ²_u/(σ²_u + σ²_r) of it; the χ² gate rejects exactly above its threshold.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]

mod common;

use common::{Noise, fix, imu, v2};
use feel_fusion::{EkfParams, Estimator, EstimatorConfig, EstimatorKind, Fix, MeasurementNoise};
use nalgebra::{Vector2, Vector4};

/// No calibration, the paper's EKF, P₀ = `p0` (velocity variances 0, so after one 1 ms
/// prediction at rest P̂ = diag(p0 + Q) exactly: F P₀ Fᵀ adds Δt·P_v terms only).
fn config(p0: [f64; 2], gate_chi2: Option<f64>) -> EstimatorConfig<f64> {
    let defaults = EkfParams::<f64>::default();
    EstimatorConfig {
        calibration_samples: 0,
        ekf: EkfParams {
            p0_diag: Vector4::new(p0[0], p0[1], 0.0, 0.0),
            gate_chi2: gate_chi2.unwrap_or(defaults.gate_chi2),
            ..defaults
        },
        ..EstimatorConfig::default()
    }
}

/// A fix (UWB or radar) at `t_us` with z = [x, y, vx, vy] and its variances.
fn fix4(t_us: u64, z: [f64; 4], var: [f64; 4]) -> Fix<f64> {
    Fix {
        t_us,
        t_meas_us: t_us,
        position_m: v2(z[0], z[1]),
        velocity_mps: v2(z[2], z[3]),
        position_var_m2: v2(var[0], var[1]),
        velocity_var_m2ps2: v2(var[2], var[3]),
    }
}

/// One update at rest from a diagonal P̂: per axis the posterior of a prior N(x̂, P̂) and two
/// independent measurements is 1/P = 1/P̂ + 1/σ²_u + 1/σ²_r, x = P (x̂/P̂ + z_u/σ²_u + z_r/σ²_r)
/// (information form, fusing the three one after another), and P stays diagonal.
#[test]
fn one_update_equals_information_form_fusion() {
    let p0 = [0.5, 0.8];
    let cfg = config(p0, None);
    let q = cfg.ekf.q_diag;
    let mut est = Estimator::new(EstimatorKind::FeelAdaptive, &cfg, v2(0.0, 0.0), 0.0).unwrap();
    est.on_imu(&imu(0, 0.0, 0.0, 0.0)).unwrap();
    let (zu, vu) = ([0.3, -0.2, 0.01, 0.02], [0.04, 0.09, 0.01, 0.02]);
    let (zr, vr) = ([0.5, 0.1, 0.015, 0.0], [0.02, 0.5, 0.001, 0.002]);
    est.push_uwb(&fix4(1000, zu, vu));
    est.push_radar(&fix4(1000, zr, vr));
    let report = est.on_imu(&imu(1000, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(
        (report.fused_uwb_meas_us, report.fused_radar_meas_us),
        (Some(1000), Some(1000))
    );
    let p_hat = [p0[0] + q[0], p0[1] + q[1], q[2], q[3]];
    let x = [
        est.position_m().x,
        est.position_m().y,
        est.velocity_mps().x,
        est.velocity_mps().y,
    ];
    let p = est.state_covariance();
    for i in 0..4 {
        let info = 1.0 / p_hat[i] + 1.0 / vu[i] + 1.0 / vr[i];
        let expect_x = (zu[i] / vu[i] + zr[i] / vr[i]) / info; // x̂ = 0
        assert!(
            (x[i] - expect_x).abs() < 1e-12,
            "x[{i}] {} vs {expect_x}",
            x[i]
        );
        assert!((p[(i, i)] - 1.0 / info).abs() < 1e-12, "P[{i}{i}]");
        for j in (0..4).filter(|&j| j != i) {
            assert!(p[(i, j)].abs() < 1e-15, "P[{i}{j}] = {}", p[(i, j)]);
        }
    }
    assert_eq!(est.gated_fixes(), 0);
}

/// A 0.5 m/s straight run along x with noisy fixes (UWB 10 Hz, radar 125 Hz) and the paper's
/// fixed R: `FeelAdaptive` with variances σ²_u : σ²_r = 3 : 7 (position) and 3 : 2 (velocity),
/// the ratios α = 0.7 and β = 0.4 imply, follows `Feel` to rounding; at equal variances it
/// departs from it (the weights are then ½).
#[test]
fn paper_ratio_variances_reproduce_feel() {
    let run = |var_u: [f64; 2], var_r: [f64; 2]| {
        let mut cfg = config([0.01, 0.01], Some(1e30));
        cfg.ekf.measurement_noise = MeasurementNoise::Fixed;
        let kinds = [EstimatorKind::Feel, EstimatorKind::FeelAdaptive];
        let mut est = kinds.map(|k| Estimator::new(k, &cfg, v2(0.0, 0.0), 0.0).unwrap());
        let mut noise = Noise::new(7);
        let mut max_diff: f64 = 0.0;
        for k in 0..5000u64 {
            let t_us = k * 1000;
            let t = t_us as f64 * 1e-6;
            let (p, v) = ([0.5 * t, 0.0], [0.5, 0.0]);
            let mut jitter = |s: f64| [p[0] + s * noise.normal(), p[1] + s * noise.normal()];
            let (pu, pr) = (jitter(0.1), jitter(0.05));
            for e in &mut est {
                if k > 0 && k % 100 == 0 {
                    e.push_uwb(&fix(t_us, pu, v, var_u[0], var_u[1]));
                }
                if k > 0 && k % 8 == 0 {
                    e.push_radar(&fix(t_us, pr, v, var_r[0], var_r[1]));
                }
                e.on_imu(&imu(t_us, 0.0, 0.0, 0.0)).unwrap();
            }
            max_diff = max_diff.max((est[0].position_m() - est[1].position_m()).norm());
        }
        max_diff
    };
    let at_ratio = run([0.03, 0.06], [0.07, 0.04]);
    assert!(at_ratio < 1e-12, "differs from Feel by {at_ratio} m");
    let equal = run([0.05, 0.05], [0.05, 0.05]);
    assert!(
        equal > 1e-3,
        "equal variances should differ from α = 0.7: {equal} m"
    );
}

/// A vehicle at rest at (2, 3) m with exact fixes except the radar's y, which carries a 1 m
/// bias and says so (σ²_y = 1 m², the end-wall-only geometry). With both fixes at every update
/// the filter settles on Z's bias: FEEL (1 − α_y) · 1 m = 0.3 m, FEEL-adaptive
/// σ²_u/(σ²_u + σ²_r) · 1 m = 0.0025/1.0025 m, and no fix is implausible.
#[test]
fn degenerate_axis_bias_closed_forms() {
    let var_u = 0.0025;
    let expect = [
        (EstimatorKind::Feel, 0.3),
        (EstimatorKind::FeelAdaptive, var_u / (var_u + 1.0)),
    ];
    let p = [2.0, 3.0];
    for (kind, bias) in expect {
        let cfg = config([0.01, 0.01], None);
        let mut est = Estimator::new(kind, &cfg, v2(p[0], p[1]), 0.0).unwrap();
        for k in 0..=10_000u64 {
            let t_us = k * 1000;
            if k > 0 && k % 100 == 0 {
                est.push_uwb(&fix4(
                    t_us,
                    [p[0], p[1], 0.0, 0.0],
                    [var_u, var_u, 0.01, 0.01],
                ));
            }
            if k > 0 && k % 8 == 0 {
                let z = [p[0], p[1] + 1.0, 0.0, 0.0];
                est.push_radar(&fix4(t_us, z, [var_u, 1.0, 0.01, 0.01]));
            }
            est.on_imu(&imu(t_us, 0.0, 0.0, 0.0)).unwrap();
        }
        let err = est.position_m() - Vector2::from(p);
        assert!(
            (err.y - bias).abs() < 1e-4,
            "{kind:?}: y error {} vs {bias}",
            err.y
        );
        assert!(err.x.abs() < 1e-9, "{kind:?}: x error {}", err.x);
        assert_eq!(est.gated_fixes(), 0, "{kind:?}");
    }
}

/// A start at rest while the fixes report 1 m/s: the first velocity innovations are far outside
/// P̂ + R (d² ≈ 1/(0.01 + Q_v) ≈ 100), so `FeelAdaptive` gates them until P̂ has grown by the
/// prediction's Q (≈ 0.044 (m/s)² after ≈ 140 ms at 0.32·10⁻³ per ms) and then locks on.
#[test]
fn gate_reopens_as_prediction_uncertainty_grows() {
    let cfg = config([0.01, 0.01], None);
    let mut est = Estimator::new(EstimatorKind::FeelAdaptive, &cfg, v2(0.0, 0.0), 0.0).unwrap();
    let mut first_fused = None;
    for k in 0..=3000u64 {
        let t_us = k * 1000;
        let x = t_us as f64 * 1e-6;
        if k > 0 && k % 8 == 0 {
            est.push_radar(&fix4(t_us, [x, 0.0, 1.0, 0.0], [1e-4, 1e-4, 0.01, 0.01]));
        }
        let report = est.on_imu(&imu(t_us, 0.0, 0.0, 0.0)).unwrap();
        if report.fused_radar_meas_us.is_some() {
            first_fused.get_or_insert(t_us);
        }
    }
    // Fused once 1/(0.01 + n·0.32e-3) ≤ 18.467 after n ms of prediction, with x ≈ 0 meanwhile
    // adding x²/(P̂_x + R) to d²: between the velocity-only bound and one second.
    let velocity_only_ms = (1.0 / 18.467 - 0.01) / 0.32e-3;
    let first_ms = first_fused.unwrap() as f64 * 1e-3;
    assert!(
        first_ms >= velocity_only_ms && first_ms < 1000.0,
        "{first_ms} ms"
    );
    assert!(est.gated_fixes() > 0);
    assert!(
        (est.position_m().x - 3.0).abs() < 0.01,
        "{}",
        est.position_m().x
    );
    assert!(
        (est.velocity_mps().x - 1.0).abs() < 0.01,
        "{}",
        est.velocity_mps().x
    );
}

/// The gate on one UWB fix with an x innovation only: d² = y²/(P̂_x + σ²_x), P̂_x = P₀ + Q_x.
/// At d² = 18 (below 18.467) the fix is fused; at d² = 19 `FeelAdaptive` leaves it out (state
/// as predicted, counted, not reported as fused) while the paper's `Feel` fuses it.
#[test]
fn gate_rejects_exactly_above_chi2_threshold() {
    let var = 0.0025;
    for (kind, d2, fused) in [
        (EstimatorKind::FeelAdaptive, 18.0, true),
        (EstimatorKind::FeelAdaptive, 19.0, false),
        (EstimatorKind::Feel, 19.0, true),
    ] {
        let cfg = config([0.01, 0.01], None);
        let s_x = 0.01 + cfg.ekf.q_diag[0] + var;
        let y = (d2 * s_x).sqrt();
        let mut est = Estimator::new(kind, &cfg, v2(0.0, 0.0), 0.0).unwrap();
        est.on_imu(&imu(0, 0.0, 0.0, 0.0)).unwrap();
        est.push_uwb(&fix4(1000, [y, 0.0, 0.0, 0.0], [var, var, 1.0, 1.0]));
        let report = est.on_imu(&imu(1000, 0.0, 0.0, 0.0)).unwrap();
        let label = format!("{kind:?} at d² = {d2}");
        assert_eq!(report.fused_uwb_meas_us.is_some(), fused, "{label}");
        assert_eq!(est.position_m().x > 0.1, fused, "{label}");
        let gated = u32::from(!fused);
        assert_eq!(est.gated_fixes(), gated, "{label}");
    }
}

/// The gate's default is the 0.999 quantile of χ²₄ (18.467), and it is validated.
#[test]
fn gate_default_and_validation() {
    // χ²₄ survival function in closed form: P(X > x) = e^(−x/2) (1 + x/2).
    let g = EkfParams::<f64>::default().gate_chi2;
    let tail = (-g / 2.0).exp() * (1.0 + g / 2.0);
    assert!((tail - 1e-3).abs() < 1e-6, "tail {tail}");
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let cfg = config([0.01, 0.01], Some(bad));
        let built = Estimator::new(EstimatorKind::FeelAdaptive, &cfg, v2(0.0, 0.0), 0.0);
        assert!(built.is_err(), "gate {bad} accepted");
    }
}
