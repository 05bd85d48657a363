//! The Adaptive Sensing Algorithm (§III-C, Algorithm 1): every `period_s` it lowers the UWB and
//! radar rates while the vehicle drives straight with nothing near, and raises them in turns
//! and (radar only) near obstacles.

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
