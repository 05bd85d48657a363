//! EKF predict + update (f64 and f32) and one ASA step, on seeded inputs.
//! `cargo bench -p feel-fusion --bench ekf -- --warm-up-time 1 --measurement-time 3`

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use feel_fusion::{Asa, AsaParams, Ekf, EkfParams};
use nalgebra::{RealField, Vector4};

/// Deterministic inputs: a linear congruential sequence in [-1, 1).
fn inputs<T: RealField + Copy>(n: usize) -> Vec<(Vector4<T>, Vector4<T>)> {
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut next = || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        nalgebra::convert::<f64, T>((s >> 11) as f64 / (1u64 << 52) as f64 - 1.0)
    };
    (0..n)
        .map(|_| {
            (
                Vector4::new(next(), next(), next(), next()),
                Vector4::new(next(), next(), next(), next()),
            )
        })
        .collect()
}

/// Benchmarks predict + update on seeded u and Z, and each half alone.
fn predict_update<T: RealField + Copy>(c: &mut Criterion, scalar: &str) {
    let params = EkfParams::<T>::default();
    let data = inputs::<T>(1024);
    let dt: T = nalgebra::convert(1e-3);
    let r = params.r_diag;
    let (q, noise) = (params.q_diag, params.process_noise);
    let mut ekf = Ekf::new(Vector4::zeros(), &params.p0_diag);
    let mut i = 0;
    c.bench_function(&format!("ekf predict+update {scalar}"), |b| {
        b.iter(|| {
            let (u, z) = &data[i % data.len()];
            i += 1;
            ekf.predict(black_box(u), dt, &q, noise);
            black_box(ekf.update(black_box(z), &r))
        });
    });
    c.bench_function(&format!("ekf predict {scalar}"), |b| {
        b.iter(|| {
            let (u, _) = &data[i % data.len()];
            i += 1;
            ekf.predict(black_box(u), dt, &q, noise);
            black_box(&ekf);
        });
    });
    let base = ekf;
    c.bench_function(&format!("ekf update {scalar}"), |b| {
        b.iter(|| {
            let (_, z) = &data[i % data.len()];
            i += 1;
            // From the same P̂ each time, so P does not shrink towards 0.
            ekf = base;
            black_box(ekf.update(black_box(z), &r))
        });
    });
}

fn benches(c: &mut Criterion) {
    predict_update::<f64>(c, "f64");
    predict_update::<f32>(c, "f32");
    let mut asa = match Asa::new(AsaParams::default()) {
        Ok(asa) => asa,
        Err(e) => panic!("paper defaults rejected: {e}"),
    };
    let mut k = 0u32;
    c.bench_function("asa step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let dtheta = if k.is_multiple_of(7) { 0.3 } else { 0.01 };
            let near = if k.is_multiple_of(11) {
                Some(0.5)
            } else {
                None
            };
            black_box(asa.step(black_box(dtheta), black_box(near)))
        });
    });
}

criterion_group!(ekf, benches);
criterion_main!(ekf);
