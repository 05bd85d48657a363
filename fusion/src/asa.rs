//! The Adaptive Sensing Algorithm (§III-C, Algorithm 1): every `period_s` it lowers the UWB and
//! radar rates while the vehicle drives straight with nothing near, and raises them in turns
//! and (radar only) near obstacles.
//!
//! Per sensor, with rate f (Algorithm 1, lines 3–13):
//! - calm period (|δθ| < θ'): if f_min < f ≤ γ then f ← max(m f + c, f_min) (clamped: the text
//!   says ASA reduces "until f_min is reached"); if f > γ then f ← γ (Algorithm 1 says f = f_max;
//!   see below); at f = f_min it stays.
//! - turn (|δθ| ≥ θ', the algorithm's `else`): if f_min ≤ f < γ then f ← γ, else f ← f_max.
//! - afterwards, if d < d' then f_r ← f_r(max) (UWB untouched).
//!
//! From the paper's start (maximum rates) every rate is f_max, γ or below γ. A rate strictly
//! between γ and f_max arises only from `Asa::with_rates`; Algorithm 1 read literally would
//! hold it for ever in calm periods, so we treat it as the `f = f_max` case (f ← γ), which is
//! what the paper's text describes, and a turn raises it to f_max (the literal `else`).
//! A non-finite δθ counts as a turn and a non-finite d is ignored (both err on the side of
//! accuracy rather than energy).

use core::fmt;

/// Rate limits and the adaptation law of one sensor (Algorithm 1: f_min, γ, f_max, m, c).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateParams {
    /// Lowest rate ASA may choose, Hz.
    pub min_hz: f64,
    /// Threshold frequency γ: the lowest rate within 1 cm of the maximum-rate accuracy, Hz.
    pub gamma_hz: f64,
    /// Highest rate of the part, Hz.
    pub max_hz: f64,
    /// Slope of the calm-period decrease f ← m·f + c (dimensionless).
    pub m: f64,
    /// Offset of the calm-period decrease f ← m·f + c, Hz.
    pub c_hz: f64,
}

/// ASA's thresholds and the two sensors' rate laws. `Default` is the paper's §IV-A setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AsaParams {
    /// Heading-change threshold θ' per period, degrees (paper: 10°).
    pub theta_deg: f64,
    /// Near-obstacle threshold d', m (paper: 1 m).
    pub near_m: f64,
    /// Adaptation period T, s (paper: 1 s).
    pub period_s: f64,
    /// UWB: f_u ∈ [5, 10] Hz, γ_u = 7 Hz, decreasing linearly (m_u = 1, c_u = −1 Hz).
    pub uwb: RateParams,
    /// Radar: f_r ∈ [4, 130] Hz, γ_r = 16 Hz, halving (m_r = 0.5, c_r = 0).
    pub radar: RateParams,
}

impl Default for AsaParams {
    fn default() -> Self {
        Self {
            theta_deg: 10.0,
            near_m: 1.0,
            period_s: 1.0,
            uwb: RateParams {
                min_hz: 5.0,
                gamma_hz: 7.0,
                max_hz: 10.0,
                m: 1.0,
                c_hz: -1.0,
            },
            radar: RateParams {
                min_hz: 4.0,
                gamma_hz: 16.0,
                max_hz: 130.0,
                m: 0.5,
                c_hz: 0.0,
            },
        }
    }
}

/// Why ASA parameters or start rates were rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AsaError {
    /// A number is NaN or infinite.
    NonFinite {
        /// The parameter, e.g. `radar.gamma_hz`.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A threshold, period or slope is not positive.
    NotPositive {
        /// The parameter, e.g. `period_s`.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The rates are not ordered 0 < f_min < γ < f_max.
    RateOrder {
        /// `uwb` or `radar`.
        sensor: &'static str,
        /// f_min, Hz.
        min_hz: f64,
        /// γ, Hz.
        gamma_hz: f64,
        /// f_max, Hz.
        max_hz: f64,
    },
    /// The calm-period law f ← m f + c does not lower every rate in (f_min, γ].
    NotDecreasing {
        /// `uwb` or `radar`.
        sensor: &'static str,
        /// m.
        m: f64,
        /// c, Hz.
        c_hz: f64,
    },
    /// A start rate given to `Asa::with_rates` lies outside [f_min, f_max].
    StartRate {
        /// `uwb` or `radar`.
        sensor: &'static str,
        /// The rate, Hz.
        hz: f64,
    },
}

impl fmt::Display for AsaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { field, value } => {
                write!(f, "ASA {field} = {value} is invalid: must be finite")
            }
            Self::NotPositive { field, value } => {
                write!(f, "ASA {field} = {value} is invalid: must be > 0")
            }
            Self::RateOrder {
                sensor,
                min_hz,
                gamma_hz,
                max_hz,
            } => write!(
                f,
                "ASA {sensor} rates min_hz = {min_hz}, gamma_hz = {gamma_hz}, max_hz = {max_hz} \
                 are invalid: must satisfy 0 < min_hz < gamma_hz < max_hz"
            ),
            Self::NotDecreasing { sensor, m, c_hz } => write!(
                f,
                "ASA {sensor} law f <- {m} f + {c_hz} is invalid: it must lower every rate in \
                 (min_hz, gamma_hz] (m f + c < f)"
            ),
            Self::StartRate { sensor, hz } => write!(
                f,
                "ASA {sensor} start rate {hz} Hz is invalid: must lie in [min_hz, max_hz]"
            ),
        }
    }
}

impl core::error::Error for AsaError {}

impl RateParams {
    /// Checks 0 < f_min < γ < f_max, finite m > 0 and c, and that the calm law lowers every
    /// rate in (f_min, γ]: (m − 1) f + c < 0 at f = γ and ≤ 0 at f = f_min (it is linear in f).
    fn validate(&self, sensor: &'static str, fields: [&'static str; 5]) -> Result<(), AsaError> {
        let values = [self.min_hz, self.gamma_hz, self.max_hz, self.m, self.c_hz];
        for (field, value) in fields.into_iter().zip(values) {
            if !value.is_finite() {
                return Err(AsaError::NonFinite { field, value });
            }
        }
        if !(0.0 < self.min_hz && self.min_hz < self.gamma_hz && self.gamma_hz < self.max_hz) {
            return Err(AsaError::RateOrder {
                sensor,
                min_hz: self.min_hz,
                gamma_hz: self.gamma_hz,
                max_hz: self.max_hz,
            });
        }
        if self.m <= 0.0 {
            return Err(AsaError::NotPositive {
                field: fields[3],
                value: self.m,
            });
        }
        let excess = |f: f64| (self.m - 1.0) * f + self.c_hz;
        if !(excess(self.gamma_hz) < 0.0 && excess(self.min_hz) <= 0.0) {
            return Err(AsaError::NotDecreasing {
                sensor,
                m: self.m,
                c_hz: self.c_hz,
            });
        }
        Ok(())
    }

    /// The rate after a period without a turn (Algorithm 1, lines 3–7).
    fn calm(&self, f: f64) -> f64 {
        if self.min_hz < f && f <= self.gamma_hz {
            (self.m * f + self.c_hz).max(self.min_hz)
        } else if f > self.gamma_hz {
            self.gamma_hz
        } else {
            f
        }
    }

    /// The rate after a period with a turn (Algorithm 1, lines 8–12).
    fn turn(&self, f: f64) -> f64 {
        if self.min_hz <= f && f < self.gamma_hz {
            self.gamma_hz
        } else {
            self.max_hz
        }
    }

    /// The next rate: `turn` or `calm`.
    fn next(&self, f: f64, turning: bool) -> f64 {
        if turning { self.turn(f) } else { self.calm(f) }
    }
}

impl AsaParams {
    /// Checks every parameter (see `AsaError`).
    pub fn validate(&self) -> Result<(), AsaError> {
        for (field, value) in [
            ("theta_deg", self.theta_deg),
            ("near_m", self.near_m),
            ("period_s", self.period_s),
        ] {
            if !value.is_finite() {
                return Err(AsaError::NonFinite { field, value });
            }
            if value <= 0.0 {
                return Err(AsaError::NotPositive { field, value });
            }
        }
        self.uwb.validate(
            "uwb",
            [
                "uwb.min_hz",
                "uwb.gamma_hz",
                "uwb.max_hz",
                "uwb.m",
                "uwb.c_hz",
            ],
        )?;
        self.radar.validate(
            "radar",
            [
                "radar.min_hz",
                "radar.gamma_hz",
                "radar.max_hz",
                "radar.m",
                "radar.c_hz",
            ],
        )
    }
}

/// Algorithm 1's state: the current UWB and radar rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Asa {
    params: AsaParams,
    theta_rad: f64,
    uwb_hz: f64,
    radar_hz: f64,
}

impl Asa {
    /// ASA at the maximum rates (Algorithm 1: "Initialize f = f_max"), after validating `params`.
    pub fn new(params: AsaParams) -> Result<Self, AsaError> {
        Self::with_rates(params, params.uwb.max_hz, params.radar.max_hz)
    }

    /// ASA starting at the given rates (Hz, each within its [f_min, f_max]), e.g. to resume.
    pub fn with_rates(params: AsaParams, uwb_hz: f64, radar_hz: f64) -> Result<Self, AsaError> {
        params.validate()?;
        for (sensor, hz, rate) in [
            ("uwb", uwb_hz, params.uwb),
            ("radar", radar_hz, params.radar),
        ] {
            if !(rate.min_hz <= hz && hz <= rate.max_hz) {
                return Err(AsaError::StartRate { sensor, hz });
            }
        }
        Ok(Self {
            params,
            theta_rad: params.theta_deg.to_radians(),
            uwb_hz,
            radar_hz,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &AsaParams {
        &self.params
    }

    /// Current UWB rate f_u, Hz.
    pub fn uwb_hz(&self) -> f64 {
        self.uwb_hz
    }

    /// Current radar rate f_r, Hz.
    pub fn radar_hz(&self) -> f64 {
        self.radar_hz
    }

    /// One pass of Algorithm 1, called every `period_s` by the simulator: `delta_theta_rad` =
    /// |heading change over the last period| (rad; its sign is ignored), `nearest_m` = radar's
    /// nearest obstacle distance (m; `None` = nothing seen). Returns (f_u, f_r) in Hz.
    pub fn step(&mut self, delta_theta_rad: f64, nearest_m: Option<f64>) -> (f64, f64) {
        // Written so that NaN counts as a turn.
        let calm = delta_theta_rad.abs() < self.theta_rad;
        let turning = !calm;
        self.uwb_hz = self.params.uwb.next(self.uwb_hz, turning);
        self.radar_hz = self.params.radar.next(self.radar_hz, turning);
        if nearest_m.is_some_and(|d| d < self.params.near_m) {
            self.radar_hz = self.params.radar.max_hz;
        }
        (self.uwb_hz, self.radar_hz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CALM: f64 = 0.0;
    /// 20° in one period: above θ' = 10°.
    const TURN: f64 = 20.0 * core::f64::consts::PI / 180.0;

    fn run(asa: &mut Asa, steps: &[(f64, Option<f64>)]) -> ([f64; 8], [f64; 8]) {
        let mut u = [0.0; 8];
        let mut r = [0.0; 8];
        for (i, (dt, d)) in steps.iter().enumerate() {
            (u[i], r[i]) = asa.step(*dt, *d);
        }
        (u, r)
    }

    /// The traces from the maximum rates, worked out by hand from Algorithm 1 with the
    /// paper's §IV-A parameters: radar 130 → 16 → 8 → 4 → 4, UWB 10 → 7 → 6 → 5 → 5.
    #[test]
    fn calm_periods_from_maximum_rates() {
        let mut asa = Asa::new(AsaParams::default()).unwrap();
        assert_eq!((asa.uwb_hz(), asa.radar_hz()), (10.0, 130.0));
        let (u, r) = run(&mut asa, &[(CALM, None); 4]);
        assert_eq!(&u[..4], &[7.0, 6.0, 5.0, 5.0]);
        assert_eq!(&r[..4], &[16.0, 8.0, 4.0, 4.0]);
    }

    /// A turn at 4 Hz raises radar to γ = 16, at 16 to 130; UWB 5 → 7 → 10 likewise.
    #[test]
    fn turns_raise_rates_in_two_steps() {
        let mut asa = Asa::new(AsaParams::default()).unwrap();
        run(&mut asa, &[(CALM, None); 3]);
        assert_eq!((asa.uwb_hz(), asa.radar_hz()), (5.0, 4.0));
        assert_eq!(asa.step(TURN, None), (7.0, 16.0));
        assert_eq!(asa.step(-TURN, None), (10.0, 130.0));
        assert_eq!(asa.step(TURN, None), (10.0, 130.0));
        // From 8 Hz (between f_min and γ) a turn gives γ too.
        let mut asa = Asa::new(AsaParams::default()).unwrap();
        run(&mut asa, &[(CALM, None); 2]);
        assert_eq!(asa.step(TURN, None), (7.0, 16.0));
    }

    /// The threshold itself counts as a turn (Algorithm 1: calm only if δθ < θ').
    #[test]
    fn heading_change_at_threshold_is_a_turn() {
        let mut asa = Asa::with_rates(AsaParams::default(), 5.0, 4.0).unwrap();
        assert_eq!(asa.step(10f64.to_radians(), None), (7.0, 16.0));
        let mut asa = Asa::with_rates(AsaParams::default(), 5.0, 4.0).unwrap();
        assert_eq!(asa.step(9.9f64.to_radians(), None), (5.0, 4.0));
    }

    /// An object nearer than d' = 1 m puts radar at 130 Hz whatever the heading does; UWB follows
    /// its own law. At exactly d' (and for nothing seen) radar adapts normally.
    #[test]
    fn near_object_forces_radar_maximum_only() {
        let mut asa = Asa::new(AsaParams::default()).unwrap();
        let (u, r) = run(
            &mut asa,
            &[
                (CALM, Some(0.5)),
                (CALM, Some(0.99)),
                (TURN, Some(0.2)),
                (CALM, Some(1.0)),
                (CALM, None),
                (CALM, Some(f64::NAN)),
            ],
        );
        assert_eq!(&u[..6], &[7.0, 6.0, 7.0, 6.0, 5.0, 5.0]);
        assert_eq!(&r[..6], &[130.0, 130.0, 130.0, 16.0, 8.0, 4.0]);
    }

    /// Clamping: with f_r(min) = 5 Hz halving 8 Hz would give 4 Hz; ASA stops at 5 Hz.
    #[test]
    fn calm_decrease_is_clamped_at_minimum() {
        let mut p = AsaParams::default();
        p.radar.min_hz = 5.0;
        let mut asa = Asa::new(p).unwrap();
        let (_, r) = run(&mut asa, &[(CALM, None); 4]);
        assert_eq!(&r[..4], &[16.0, 8.0, 5.0, 5.0]);
    }

    /// A rate strictly between γ and f_max (only via `with_rates`): a calm period lowers it to
    /// γ, a turn raises it to f_max.
    #[test]
    fn rate_between_gamma_and_maximum() {
        let mut asa = Asa::with_rates(AsaParams::default(), 8.5, 50.0).unwrap();
        assert_eq!(asa.step(CALM, None), (7.0, 16.0));
        let mut asa = Asa::with_rates(AsaParams::default(), 8.5, 50.0).unwrap();
        assert_eq!(asa.step(TURN, None), (10.0, 130.0));
    }

    #[test]
    fn non_finite_heading_change_counts_as_turn() {
        let mut asa = Asa::with_rates(AsaParams::default(), 5.0, 4.0).unwrap();
        assert_eq!(asa.step(f64::NAN, None), (7.0, 16.0));
    }

    #[test]
    fn validation_rejects_bad_parameters() {
        type Case = (fn(&mut AsaParams), AsaError);
        let ok = AsaParams::default();
        assert!(ok.validate().is_ok());
        let cases: [Case; 7] = [
            (
                |p| p.uwb.gamma_hz = 10.0,
                AsaError::RateOrder {
                    sensor: "uwb",
                    min_hz: 5.0,
                    gamma_hz: 10.0,
                    max_hz: 10.0,
                },
            ),
            (
                |p| p.radar.min_hz = 0.0,
                AsaError::RateOrder {
                    sensor: "radar",
                    min_hz: 0.0,
                    gamma_hz: 16.0,
                    max_hz: 130.0,
                },
            ),
            (
                |p| p.radar.m = 0.0,
                AsaError::NotPositive {
                    field: "radar.m",
                    value: 0.0,
                },
            ),
            (
                |p| p.uwb.c_hz = 0.5,
                AsaError::NotDecreasing {
                    sensor: "uwb",
                    m: 1.0,
                    c_hz: 0.5,
                },
            ),
            (
                |p| p.radar.m = 1.2,
                AsaError::NotDecreasing {
                    sensor: "radar",
                    m: 1.2,
                    c_hz: 0.0,
                },
            ),
            (
                |p| p.period_s = 0.0,
                AsaError::NotPositive {
                    field: "period_s",
                    value: 0.0,
                },
            ),
            (
                |p| p.theta_deg = f64::INFINITY,
                AsaError::NonFinite {
                    field: "theta_deg",
                    value: f64::INFINITY,
                },
            ),
        ];
        for (break_it, expected) in cases {
            let mut p = ok;
            break_it(&mut p);
            assert_eq!(Asa::new(p), Err(expected));
        }
        let mut p = ok;
        p.uwb.max_hz = f64::NAN;
        assert!(matches!(
            Asa::new(p),
            Err(AsaError::NonFinite {
                field: "uwb.max_hz",
                ..
            })
        ));
        assert_eq!(
            Asa::with_rates(ok, 11.0, 130.0),
            Err(AsaError::StartRate {
                sensor: "uwb",
                hz: 11.0
            })
        );
    }
}
