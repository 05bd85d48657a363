//! Helpers shared by the integration tests: a seeded noise source and message builders.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]
#![allow(dead_code)] // each test binary uses a different subset

use feel_fusion::{Fix, ImuSample, TimeUs};
use nalgebra::{RealField, Vector2};

/// SplitMix64 (Steele et al. 2014) with Box–Muller normals: deterministic, dependency-free.
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }
}

pub fn lit<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}

pub fn v2<T: RealField + Copy>(x: f64, y: f64) -> Vector2<T> {
    Vector2::new(lit(x), lit(y))
}

pub fn imu<T: RealField + Copy>(t_us: TimeUs, ax: f64, ay: f64, gz: f64) -> ImuSample<T> {
    ImuSample {
        t_us,
        accel_body_mps2: v2(ax, ay),
        gyro_z_radps: lit(gz),
    }
}

/// A fix (UWB or radar) measured and delivered at `t_us`: position p, velocity v, variances
/// (pv, vv).
pub fn fix<T: RealField + Copy>(
    t_us: TimeUs,
    p: [f64; 2],
    v: [f64; 2],
    pv: f64,
    vv: f64,
) -> Fix<T> {
    Fix {
        t_us,
        t_meas_us: t_us,
        position_m: v2(p[0], p[1]),
        velocity_mps: v2(v[0], v[1]),
        position_var_m2: v2(pv, pv),
        velocity_var_m2ps2: v2(vv, vv),
    }
}

/// A circle of radius R = 2 m about (5, 4) m at ω = 0.5 rad/s (v = 1 m/s), counter-clockwise,
/// starting at (7, 4) heading +y. Returns (position, velocity, heading) at `t_s`; the exact IMU
/// then reads forward acceleration 0, left acceleration v ω = 0.5 m/s², yaw rate ω.
pub struct Circle;

impl Circle {
    pub const R: f64 = 2.0;
    pub const W: f64 = 0.5;
    pub const CENTER: [f64; 2] = [5.0, 4.0];

    pub fn at(t_s: f64) -> ([f64; 2], [f64; 2], f64) {
        let a = Self::W * t_s;
        let p = [
            Self::CENTER[0] + Self::R * a.cos(),
            Self::CENTER[1] + Self::R * a.sin(),
        ];
        let v = [-Self::R * Self::W * a.sin(), Self::R * Self::W * a.cos()];
        (p, v, a + core::f64::consts::FRAC_PI_2)
    }

    pub fn imu<T: RealField + Copy>(t_us: TimeUs) -> ImuSample<T> {
        imu(t_us, 0.0, Self::R * Self::W * Self::W, Self::W)
    }
}
