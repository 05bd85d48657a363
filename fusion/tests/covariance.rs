//! Property test: over 10⁶ random steps (1000 cases × 1000 IMU samples, random kinds, filter
//! readings, f32 and f64, accelerations, turn rates, fix rates, values and variances spanning 14
//! decades) the
//! state covariance stays symmetric, positive semi-definite and finite, and the state finite.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]

mod common;

use common::{Noise, fix, imu, v2};
use feel_fusion::{
    EkfParams, Estimator, EstimatorConfig, EstimatorKind, MeasurementNoise, MeasurementPolicy,
    ProcessNoise,
};
use nalgebra::{ComplexField, RealField, SymmetricEigen};
use proptest::prelude::*;

const STEPS: u64 = 1000;

/// Log-uniform in [10^lo, 10^hi].
fn log_uniform(noise: &mut Noise, lo: f64, hi: f64) -> f64 {
    10f64.powf(lo + (hi - lo) * noise.uniform())
}

/// One case: `STEPS` random IMU samples and fixes through an estimator over scalar `T`;
/// `eps` is `T`'s relative rounding tolerance for the eigenvalue check.
#[allow(clippy::too_many_arguments)]
fn run<T: RealField + Copy>(
    seed: u64,
    kind: EstimatorKind,
    ekf: EkfParams<T>,
    uwb_every: u64,
    radar_every: u64,
    accel_scale: f64,
    eps: f64,
) -> Result<(), TestCaseError> {
    let mut noise = Noise::new(seed);
    let cfg = EstimatorConfig {
        ekf,
        calibration_samples: 10,
        ..EstimatorConfig::default()
    };
    let mut est = Estimator::<T>::new(kind, &cfg, v2(1.0, 1.0), T::zero())
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    for k in 0..STEPS {
        let t = k * 1000 + noise.next_u64() % 1000;
        let p = [20.0 * noise.normal(), 20.0 * noise.normal()];
        let v = [2.0 * noise.normal(), 2.0 * noise.normal()];
        if k % uwb_every == 0 {
            let (pv, vv) = (
                log_uniform(&mut noise, -8.0, 6.0),
                log_uniform(&mut noise, -8.0, 6.0),
            );
            est.push_uwb(&fix(t, p, v, pv, vv));
        }
        if k % radar_every == 0 {
            let (pv, vv) = (
                log_uniform(&mut noise, -8.0, 6.0),
                log_uniform(&mut noise, -8.0, 6.0),
            );
            est.push_radar(&fix(t, p, v, pv, vv));
        }
        let s = imu(
            t,
            accel_scale * noise.normal(),
            accel_scale * noise.normal(),
            3.0 * noise.normal(),
        );
        // Errors (a singular S) are allowed; a panic or a bad P is not.
        let _ = est.on_imu(&s);
        let pm = est.state_covariance();
        prop_assert!(
            pm.iter().all(ComplexField::is_finite),
            "P not finite at {}: {}",
            k,
            pm
        );
        prop_assert!(
            est.position_m()
                .iter()
                .chain(est.velocity_mps().iter())
                .all(ComplexField::is_finite)
        );
        prop_assert!(pm == pm.transpose(), "P not symmetric at {}: {}", k, pm);
        let scale: T = pm.amax();
        let min_eig = SymmetricEigen::new(pm).eigenvalues.min();
        prop_assert!(
            min_eig >= -scale * nalgebra::convert::<f64, T>(eps),
            "P not PSD at {}: min eigenvalue {}, P = {}",
            k,
            min_eig,
            pm
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn covariance_stays_symmetric_psd_finite(
        seed in any::<u64>(),
        kind in 0usize..3,
        through_control in any::<bool>(),
        fresh in any::<bool>(),
        fixed_r in any::<bool>(),
        single in any::<bool>(),
        uwb_every in 1u64..200,
        radar_every in 1u64..50,
        accel_scale in 0.0f64..20.0,
    ) {
        let process_noise = if through_control { ProcessNoise::ThroughControl } else { ProcessNoise::State };
        let measurement = if fresh { MeasurementPolicy::Fresh } else { MeasurementPolicy::default() };
        let measurement_noise = if fixed_r { MeasurementNoise::Fixed } else { MeasurementNoise::FromFixes };
        let kind = EstimatorKind::ALL[kind];
        if single {
            let ekf = EkfParams::<f32> { process_noise, measurement, measurement_noise, ..EkfParams::default() };
            run(seed, kind, ekf, uwb_every, radar_every, accel_scale, 1e-5)?;
        } else {
            let ekf = EkfParams::<f64> { process_noise, measurement, measurement_noise, ..EkfParams::default() };
            run(seed, kind, ekf, uwb_every, radar_every, accel_scale, 1e-12)?;
        }
    }
}
