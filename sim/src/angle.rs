//! Angles, shared by every folder: the one wrap the vehicle, its controller and the loop use,
//! and the Euclidean remainder that wraps angles and distances along loops.

use std::f64::consts::{PI, TAU};

/// `x.rem_euclid(m)`, bit for bit, without the library's `fmod` when `x` already lies in
/// `[0, m)`: the usual case in the loop (an angle mid-circle, a distance within a lap), where
/// the remainder is `x` itself; otherwise the library's.
#[inline]
pub fn rem_euclid(x: f64, m: f64) -> f64 {
    if (0.0..m).contains(&x) {
        x
    } else {
        x.rem_euclid(m)
    }
}

/// `angle` wrapped into (−π, π], rad.
pub fn wrap_angle(angle: f64) -> f64 {
    let wrapped = rem_euclid(angle + PI, TAU) - PI;
    if wrapped <= -PI {
        wrapped + TAU
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rem_euclid_is_the_library_s_bit_for_bit() {
        // Inside [0, m), at its ends, outside on both sides, and signed zeros and NaN.
        let m = 2.5;
        for x in [
            0.0,
            -0.0,
            1e-300,
            1.25,
            m - 1e-15,
            m,
            m + 1e-15,
            7.3,
            -1e-300,
            -0.1,
            -7.3,
        ] {
            assert_eq!(rem_euclid(x, m).to_bits(), x.rem_euclid(m).to_bits(), "{x}");
        }
        assert!(rem_euclid(f64::NAN, m).is_nan());
        assert_eq!(
            rem_euclid(1.0, TAU).to_bits(),
            1.0f64.rem_euclid(TAU).to_bits()
        );
    }

    #[test]
    fn wrap_angle_stays_in_the_half_open_circle() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI - 0.1) + 0.1).abs() < 1e-12);
    }
}
