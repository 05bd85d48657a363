//! Errors of the estimator (values, never panics).

use core::fmt;

use crate::msg::TimeUs;

/// Why an estimator could not be built or a sample was not used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FusionError {
    /// A configuration number is out of range.
    InvalidParameter {
        /// The parameter, e.g. `ekf.alpha`.
        field: &'static str,
        /// Its (first offending) value, converted to `f64`.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// An IMU sample holds NaN or infinity; it was rejected and the state is unchanged.
    NonFiniteInput,
    /// An IMU sample is not later than the previous one; it was rejected.
    TimeNotIncreasing {
        /// Time of the previous accepted sample, µs.
        previous_us: TimeUs,
        /// Time of the rejected sample, µs.
        t_us: TimeUs,
    },
    /// S = P̂ + R is not positive definite; the update was skipped (the prediction stands).
    SingularInnovation,
    /// The update would have produced a non-finite state; it was skipped (the prediction stands).
    NonFiniteState,
}

impl fmt::Display for FusionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter {
                field,
                value,
                allowed,
            } => write!(f, "{field} = {value} is invalid: must be {allowed}"),
            Self::NonFiniteInput => f.write_str("IMU sample is not finite (NaN or infinity)"),
            Self::TimeNotIncreasing { previous_us, t_us } => write!(
                f,
                "IMU sample at {t_us} us is not later than the previous one at {previous_us} us"
            ),
            Self::SingularInnovation => {
                f.write_str("innovation covariance S = P + R is not positive definite")
            }
            Self::NonFiniteState => f.write_str("the update would make the state non-finite"),
        }
    }
}

impl core::error::Error for FusionError {}
