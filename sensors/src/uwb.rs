//! DWM1001 UWB tag (DW1000 radio) ranging by single-sided two-way ranging (SS-TWR) to fixed
//! anchors, and the tag's location engine (position by Gauss–Newton least squares, velocity
//! from successive fixes, covariance from the geometry: GDOP·σ).
//!
//! Per anchor range: true distance + Gaussian LOS noise + received-level bias (Decawave
//! APS011) + SS-TWR clock-offset error (APS011 §3, APS014) + the anchor's and the tag's
//! antenna-delay residuals and their temperature drift (DW1000 user manual, APS014) + for
//! every obstacle crossed an exponential NLOS bias and extra spread (the material table,
//! [`crate::geometry::MaterialProps`]); quantized to the DW1000 timestamp resolution. A range
//! is lost while its link is in the bad state of a two-state outage chain
//! ([`crate::link`]) whose outage share is the line of sight's and the obstacles'.

use feel_fusion::UwbFix;
use nalgebra::{Matrix2, Point2, Vector2};
use rand::RngExt;
use rand_distr::{Exp1, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{SensorError, latency, non_negative, positive, probability, require};
use crate::field::ExpField;
use crate::geometry::Geometry;
use crate::link::OutageChain;
use crate::rng::{Draws, Keyed, OBJECT};
use crate::truth::GroundTruth;

const SENSOR: &str = "dwm1001";

/// The key item of what belongs to the tag itself (the anchors' are their indices).
const TAG: u64 = u64::MAX;

/// Speed of light, m/s.
pub const SPEED_OF_LIGHT_MPS: f64 = 299_792_458.0;

/// Range bias vs received level at 64 MHz PRF, the DWM1001 firmware's setting (preamble
/// codes 9–12 on channel 5): APS011 ("Sources of error in DW1000 based two-way ranging"),
/// Table 2, 500 MHz channels, one value every 2 dBm from −93 to −61 dBm, m.
const LEVEL_BIAS_64MHZ_M: [f64; 17] = [
    0.081, 0.076, 0.071, 0.062, 0.049, 0.042, 0.035, 0.021, 0.0, -0.027, -0.051, -0.069, -0.082,
    -0.093, -0.100, -0.105, -0.110,
];

/// The same at 16 MHz PRF, m: APS011's end points (+11.0 cm at −93 dBm, −19.8 cm at
/// −61 dBm, DESIGN.md); the values between are this model's earlier approximate readings of
/// its curve, interpolated to the 2 dBm grid.
const LEVEL_BIAS_16MHZ_M: [f64; 17] = [
    0.110, 0.095, 0.080, 0.065, 0.050, 0.030, 0.010, -0.015, -0.040, -0.065, -0.090, -0.115,
    -0.140, -0.160, -0.180, -0.190, -0.198,
];

/// Largest `clock_offset_ppm`, ppm: IEEE 802.15.4's UWB PHY holds each device's clock within
/// ±20 ppm, so tag and anchor differ by at most 40 ppm even uncorrected (margin to 100).
const MAX_CLOCK_OFFSET_PPM: f64 = 100.0;

/// `tx_eirp_dbm` allowed, dBm. 0 dBm (1 mW) is 14 dB above the regulatory −14.3 dBm, more
/// than the DW1000's largest smart-power boost (9 dB, user manual §7.2.31); −60 dBm is 12 dB
/// below the bottom of its 33.5 dB transmit gain range set at that limit (§7.2.31.1).
const TX_EIRP_RANGE_DBM: core::ops::RangeInclusive<f64> = -60.0..=0.0;

/// Received level of the tables' first entry, dBm, and their spacing, dB (APS011 Table 2).
const LEVEL_BIAS_FIRST_DBM: f64 = -93.0;
const LEVEL_BIAS_STEP_DB: f64 = 2.0;

/// Pulse repetition frequency of the DW1000's preamble (the level bias depends on it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Prf {
    /// 16 MHz.
    Mhz16,
    /// 64 MHz: the DWM1001 firmware's setting.
    Mhz64,
}

/// The APS011 range bias at received level `level_dbm` for `prf`, m: the table interpolated
/// linearly, held constant beyond its ends.
pub fn level_bias_m(prf: Prf, level_dbm: f64) -> f64 {
    let table: &[f64; 17] = match prf {
        Prf::Mhz16 => &LEVEL_BIAS_16MHZ_M,
        Prf::Mhz64 => &LEVEL_BIAS_64MHZ_M,
    };
    let at = ((level_dbm - LEVEL_BIAS_FIRST_DBM) / LEVEL_BIAS_STEP_DB).clamp(0.0, 16.0);
    let i = (at as usize).min(15);
    let f = at - i as f64;
    table[i] + (table[i + 1] - table[i]) * f
}

/// DWM1001 parameters. `Default`: DW1000 datasheet rev 2.09 and user manual rev 2.11,
/// Decawave APS011/APS014/APS006, DESIGN.md "Sensor facts".
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dwm1001Params {
    /// LOS range noise σ, m. 0.05 m: DESIGN.md's "≈±10 cm" LOS ranging read as a 2σ band
    /// (DW1000 datasheet §1: "±10 cm" accuracy).
    pub sigma_los_m: f64,
    /// Range quantum, m: c × one DW1000 timestamp tick 1/(128·499.2 MHz) = 15.65 ps ⇒ 4.69 mm
    /// (user manual §3.4).
    pub quantum_m: f64,
    /// Apply the received-level range bias of APS011.
    pub level_bias: bool,
    /// The preamble's PRF, which selects APS011's level-bias table (64 MHz: the DWM1001
    /// firmware's setting).
    pub prf: Prf,
    /// Transmit EIRP, dBm: the regulatory −41.3 dBm/MHz over the 499.2 MHz channel.
    pub tx_eirp_dbm: f64,
    /// Carrier frequency, Hz (channel 5: 6489.6 MHz, the DWM1001 default).
    pub carrier_hz: f64,
    /// SS-TWR reply time of the anchor, µs.
    pub reply_time_us: f64,
    /// Bound of the residual tag–anchor clock offset after carrier-integrator correction,
    /// ppm (APS014: the correction leaves ≈0.1 ppm); drawn uniformly per anchor and seed.
    /// SS-TWR then errs by ½·c·T_reply·e.
    pub clock_offset_ppm: f64,
    /// Share of the time an LOS link is out (the outage chain's stationary bad share; each
    /// obstacle on the path adds its material's share). 0.01: the low end of the 1–10 % LOS
    /// outages reported for UWB links; the paper's rooms are small (received levels of
    /// −60 to −80 dBm, well above the DW1000's sensitivity), so LOS losses come from
    /// interference and collisions, not from the link budget (engineering estimate).
    pub los_dropout_probability: f64,
    /// Mean time a link's fade level holds before it is redrawn, s (the outage chain of
    /// [`crate::link`]: an outage of share π lasts `outage_coherence_s`/(1 − π) on average;
    /// 0.2 s gives LOS outages of 0.2 s, two cycles at 10 Hz, and 0.29 s behind concrete).
    /// Engineering estimate: a body or cart shadowing the path, or the tag moving off a
    /// deep fade (the 0.5 m multipath correlation at 1.1 m/s is 0.45 s), lasts some tenths
    /// of a second. 0 switches bursts off: an independent draw every cycle.
    pub outage_coherence_s: f64,
    /// Mean first-path-to-total power gap in LOS, dB. The DW1000 user manual (§4.7.1) gives
    /// the rule of thumb that a gap under 6 dB is likely LOS and one over 10 dB likely NLOS;
    /// 3 dB, with [`Self::first_path_gap_sigma_db`], puts 97.7 % of LOS ranges under its 6 dB
    /// line (an engineering estimate placed in the manual's LOS band, not a measured spread).
    pub los_first_path_gap_db: f64,
    /// Spread of the power gap, dB (1.5 dB: the LOS band's 6 dB line two σ above the mean).
    pub first_path_gap_sigma_db: f64,
    /// Gap above which the tag treats a range as NLOS, dB (DW1000 user manual §4.7.1,
    /// APS006 part 3: > 10 dB suggests NLOS).
    pub nlos_gap_threshold_db: f64,
    /// Range σ the location engine assumes for a range it suspects of NLOS, m (the NLOS
    /// biases of the materials table are tens of cm to ~1 m).
    pub sigma_nlos_suspected_m: f64,
    /// Fix latency from ranging to the MCU, µs: the PANS `dwm_loc_get` TLV response with four
    /// anchors (109 bytes) over the 115 200 Bd UART takes 109·10/115 200 s = 9.46 ms.
    pub latency_us: u64,
    /// Longest gap between fixes that still gives a velocity by differencing, s.
    pub max_velocity_gap_s: f64,
    /// Velocity variance reported when no velocity can be differenced, (m/s)².
    pub unknown_velocity_var_m2ps2: f64,
    /// Correlation length of the NLOS multipath field over the floor, m: the exponential
    /// factor of a path's NLOS bias belongs to the place (one field per anchor, see
    /// `crate::field`), so passing the same spot twice gives the same error there, as UWB
    /// errors repeat along repeated trajectories (UTIL, Zhao et al., IJRR 2024). 0.5 m is an
    /// engineering estimate (a few wavelengths of the clutter's size); 0 switches the field
    /// off, for a fresh factor every cycle.
    pub multipath_correlation_m: f64,
    /// Relative σ of the per-cycle spread of that factor about the field's value (timing
    /// jitter of the first path): an engineering estimate.
    pub multipath_sample_spread: f64,
    /// σ of each device's antenna-delay residual after calibration, as a range offset, m;
    /// every anchor and the tag get one constant offset (anchors from the site, the tag from
    /// the run). 0.01 m: an engineering estimate of what the user manual's procedure (the
    /// antenna-delay calibration section; APS014 for systems) leaves: the mean of 1000 ranges
    /// at a known distance (σ_LOS/√1000 ≈ 1.6 mm), the delay register's step (one 15.65 ps
    /// tick, 4.69 mm of range, ±2.3 mm) and how well the reference distance is known (a tape
    /// measure: about 1 cm, the largest term). 0 switches it off.
    pub antenna_delay_sigma_m: f64,
    /// Drift of the reported range with temperature, m/°C (DW1000 user manual, antenna
    /// delay calibration section: "typically the reported range will vary by 2.15 mm/°C").
    pub temperature_drift_m_per_c: f64,
    /// Temperature of the parts during the run, °C (default: the calibration temperature,
    /// so no drift).
    pub temperature_c: f64,
    /// Temperature at which the antenna delays were calibrated, °C (20 °C: a room).
    pub calibration_temperature_c: f64,
}

impl Default for Dwm1001Params {
    fn default() -> Self {
        Self {
            sigma_los_m: 0.05,
            quantum_m: SPEED_OF_LIGHT_MPS / (128.0 * 499.2e6),
            level_bias: true,
            prf: Prf::Mhz64,
            tx_eirp_dbm: -41.3 + 10.0 * 499.2_f64.log10(),
            carrier_hz: 6489.6e6,
            reply_time_us: 300.0,
            clock_offset_ppm: 0.1,
            los_dropout_probability: 0.01,
            los_first_path_gap_db: 3.0,
            first_path_gap_sigma_db: 1.5,
            nlos_gap_threshold_db: 10.0,
            sigma_nlos_suspected_m: 0.5,
            latency_us: 9_460,
            max_velocity_gap_s: 1.0,
            unknown_velocity_var_m2ps2: 100.0,
            multipath_correlation_m: 0.5,
            multipath_sample_spread: 0.1,
            outage_coherence_s: 0.2,
            antenna_delay_sigma_m: 0.01,
            temperature_drift_m_per_c: 0.00215,
            temperature_c: 20.0,
            calibration_temperature_c: 20.0,
        }
    }
}

impl Dwm1001Params {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SensorError> {
        for (field, value) in [
            ("sigma_los_m", self.sigma_los_m),
            ("carrier_hz", self.carrier_hz),
            ("max_velocity_gap_s", self.max_velocity_gap_s),
            (
                "unknown_velocity_var_m2ps2",
                self.unknown_velocity_var_m2ps2,
            ),
        ] {
            positive(SENSOR, field, value)?;
        }
        for (field, value) in [
            ("quantum_m", self.quantum_m),
            ("reply_time_us", self.reply_time_us),
            ("first_path_gap_sigma_db", self.first_path_gap_sigma_db),
            ("sigma_nlos_suspected_m", self.sigma_nlos_suspected_m),
            ("los_first_path_gap_db", self.los_first_path_gap_db),
            ("nlos_gap_threshold_db", self.nlos_gap_threshold_db),
            ("multipath_correlation_m", self.multipath_correlation_m),
            ("multipath_sample_spread", self.multipath_sample_spread),
            ("outage_coherence_s", self.outage_coherence_s),
            ("antenna_delay_sigma_m", self.antenna_delay_sigma_m),
        ] {
            non_negative(SENSOR, field, value)?;
        }
        require(
            (0.0..=MAX_CLOCK_OFFSET_PPM).contains(&self.clock_offset_ppm),
            SENSOR,
            "clock_offset_ppm",
            self.clock_offset_ppm,
            "0 to 100 ppm, a bound of the offset's size (IEEE 802.15.4 UWB clocks: ±20 ppm each)",
        )?;
        require(
            TX_EIRP_RANGE_DBM.contains(&self.tx_eirp_dbm),
            SENSOR,
            "tx_eirp_dbm",
            self.tx_eirp_dbm,
            "−60 to 0 dBm (regulatory limit −14.3 dBm; DW1000 transmit gain range 33.5 dB)",
        )?;
        require(
            self.temperature_drift_m_per_c.is_finite(),
            SENSOR,
            "temperature_drift_m_per_c",
            self.temperature_drift_m_per_c,
            "a finite number",
        )?;
        for (field, value) in [
            ("temperature_c", self.temperature_c),
            ("calibration_temperature_c", self.calibration_temperature_c),
        ] {
            require(
                (-40.0..=85.0).contains(&value),
                SENSOR,
                field,
                value,
                "−40 to 85 °C, the DW1000's operating range (datasheet)",
            )?;
        }
        latency(SENSOR, "latency_us", self.latency_us)?;
        probability(
            SENSOR,
            "los_dropout_probability",
            self.los_dropout_probability,
        )
    }
}

impl Dwm1001Params {
    /// The defaults with unbiased LOS ranging: no level bias, no clock offset, no antenna
    /// delay residual, no LOS dropout; only the Gaussian LOS noise and the timestamp
    /// quantization remain (for ablation and closed-form checks; obstacles still act).
    pub fn unbiased() -> Self {
        Self {
            level_bias: false,
            clock_offset_ppm: 0.0,
            antenna_delay_sigma_m: 0.0,
            los_dropout_probability: 0.0,
            ..Self::default()
        }
    }

    /// Received level at distance `d_m` after `attenuation_db` of obstacles, dBm (free-space
    /// Friis loss, 0 dBi antennas).
    pub fn rx_level_dbm(&self, d_m: f64, attenuation_db: f64) -> f64 {
        let fspl = 20.0
            * (4.0 * core::f64::consts::PI * d_m.max(0.1) * self.carrier_hz / SPEED_OF_LIGHT_MPS)
                .log10();
        self.tx_eirp_dbm - fspl - attenuation_db
    }

    /// The weight the location engine gives a range, 1/m²: 1/(σ² + q²/12), σ the LOS σ, or
    /// `sigma_nlos_suspected_m` for a range its power-gap test flags (`suspected`), q the
    /// range quantum.
    pub fn range_weight(&self, suspected: bool) -> f64 {
        let sigma = if suspected {
            self.sigma_nlos_suspected_m
        } else {
            self.sigma_los_m
        };
        1.0 / (sigma * sigma + self.quantum_m.powi(2) / 12.0)
    }

    /// The range offset of the temperature drift, m: `temperature_drift_m_per_c` ×
    /// (`temperature_c` − `calibration_temperature_c`), the same on every range.
    pub fn temperature_offset_m(&self) -> f64 {
        self.temperature_drift_m_per_c * (self.temperature_c - self.calibration_temperature_c)
    }

    /// Bound of the SS-TWR clock-offset range error, m: ½·c·T_reply·e at the largest
    /// residual offset e = `clock_offset_ppm` (each anchor's error is uniform within ±this,
    /// as [`Dwm1001::new`] draws it).
    pub fn clock_bias_bound_m(&self) -> f64 {
        0.5 * SPEED_OF_LIGHT_MPS * self.reply_time_us * 1e-6 * (self.clock_offset_ppm * 1e-6)
    }
}

/// What one obstacle crossing does to a range, from the material table
/// ([`crate::geometry::MaterialProps`]): per-crossing numbers refer to the nominal thickness;
/// a shorter chord (a grazed corner) scales them down, furniture thicker than nominal is
/// hollow (the scale is capped at 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Mean of the exponential NLOS bias, m (the bias is this times a unit-mean factor).
    pub bias_mean_m: f64,
    /// Extra Gaussian range spread, m.
    pub sigma_m: f64,
    /// Probability that the crossing drops the range.
    pub dropout_probability: f64,
    /// First-path attenuation, dB.
    pub attenuation_db: f64,
}

impl Crossing {
    /// The crossing of `thickness_m` of `material`.
    pub fn of(material: crate::geometry::Material, thickness_m: f64) -> Self {
        let props = material.props();
        let scale = (thickness_m / props.nominal_thickness_m).min(1.0);
        Self {
            bias_mean_m: props.uwb_nlos_bias_mean_m * scale,
            sigma_m: props.uwb_nlos_sigma_m * scale,
            dropout_probability: props.uwb_dropout_probability * scale,
            attenuation_db: props.uwb_attenuation_db * scale,
        }
    }
}

/// One anchor's range in a ranging cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnchorRange {
    /// Anchor index (into the anchors given to [`Dwm1001::new`]).
    pub anchor: usize,
    /// Measured range, m.
    pub range_m: f64,
    /// Ground truth: the anchor–tag segment crosses an obstacle (for display and tests).
    pub nlos: bool,
    /// First-path to total received power gap, dB, as the tag reports it (> the threshold
    /// suggests NLOS, see [`AnchorRange::nlos_suspected`]).
    pub first_path_gap_db: f64,
    /// Received level, dBm.
    pub rx_level_dbm: f64,
    /// Ground truth: the true anchor–tag distance, m.
    pub true_range_m: f64,
    /// Whether the tag's power-gap test flags this range as NLOS.
    pub nlos_suspected: bool,
}

/// The result of one ranging cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct UwbMeasurement {
    /// Ranges that arrived (dropped and disabled anchors are absent).
    pub ranges: Vec<AnchorRange>,
    /// The location engine's fix (`None` with fewer than three ranges or a degenerate
    /// geometry).
    pub fix: Option<UwbFix<f64>>,
}

/// An error naming `field` unless every place in `places` has finite coordinates.
fn finite_places(field: &'static str, places: &[Point2<f64>]) -> Result<(), SensorError> {
    places.iter().try_for_each(|a| {
        require(
            a.x.is_finite() && a.y.is_finite(),
            SENSOR,
            field,
            a.x + a.y,
            "finite coordinates",
        )
    })
}

/// A simulated DWM1001 tag ranging to fixed anchors.
#[derive(Clone, Debug)]
pub struct Dwm1001 {
    p: Dwm1001Params,
    /// Its random stream: clock offsets keyed by [`OBJECT`] and anchor, the tag's antenna
    /// delay by [`OBJECT`] and [`TAG`], a cycle's noise by its instant and anchor.
    keyed: Keyed,
    anchors: Vec<Point2<f64>>,
    /// Where the location engine believes them: their surveyed places, m.
    surveyed: Vec<Point2<f64>>,
    enabled: Vec<bool>,
    extra_bias_m: Vec<f64>,
    /// Constant range error per anchor, m: the SS-TWR clock offset, the anchor's and the
    /// tag's antenna-delay residuals and their temperature drift.
    offset_m: Vec<f64>,
    /// Per anchor, the NLOS factor over the floor (`None`: a fresh draw every cycle).
    multipath: Vec<Option<ExpField>>,
    /// The links' outage chains, item = anchor (`None`: an independent draw every cycle).
    outage: Option<OutageChain>,
    /// Previous fix: time, µs, position, covariance.
    last: Option<(u64, Vector2<f64>, Matrix2<f64>)>,
}

impl Dwm1001 {
    /// A tag ranging to `anchors` (world frame, m); noise, the tag's antenna delay and the
    /// outages from the run's `seed` (streams `"uwb"`, `"uwb-outage"`), what belongs to the
    /// installation from the site's `site_key`: the multipath field over the floor and the
    /// anchors' antenna delays (every run at a site sees the same).
    pub fn new(
        p: Dwm1001Params,
        anchors: &[Point2<f64>],
        seed: u64,
        site_key: u64,
    ) -> Result<Self, SensorError> {
        p.validate()?;
        require(
            anchors.len() >= 3,
            SENSOR,
            "anchors",
            anchors.len() as f64,
            "at least 3 anchors",
        )?;
        finite_places("anchors", anchors)?;
        let keyed = Keyed::new(seed, "uwb");
        let installed = Keyed::new(site_key, "uwb-antenna-delay");
        let delay = |rng: &mut Draws| -> f64 {
            p.antenna_delay_sigma_m * rng.sample::<f64, _>(StandardNormal)
        };
        let common = delay(&mut keyed.draws(OBJECT, TAG)) + p.temperature_offset_m();
        let offset_m = (0..anchors.len() as u64)
            .map(|i| {
                let u: f64 = keyed.draws(OBJECT, i).random();
                let clock = p.clock_bias_bound_m() * (2.0 * u - 1.0);
                clock + delay(&mut installed.draws(OBJECT, i)) + common
            })
            .collect();
        let outage = (p.outage_coherence_s > 0.0)
            .then(|| OutageChain::new(Keyed::new(seed, "uwb-outage"), p.outage_coherence_s));
        let field = Keyed::new(site_key, "uwb-multipath");
        let multipath = (0..anchors.len() as u64)
            .map(|i| {
                (p.multipath_correlation_m > 0.0)
                    .then(|| ExpField::new(field, i, p.multipath_correlation_m))
            })
            .collect();
        Ok(Self {
            p,
            keyed,
            multipath,
            anchors: anchors.to_vec(),
            surveyed: anchors.to_vec(),
            enabled: vec![true; anchors.len()],
            extra_bias_m: vec![0.0; anchors.len()],
            offset_m,
            outage,
            last: None,
        })
    }

    /// The anchors where they are, world frame, m (the ranges are to these).
    pub fn anchors(&self) -> &[Point2<f64>] {
        &self.anchors
    }

    /// Tells the location engine where the anchors were surveyed, m (by default where they
    /// are): its fix solves against these, the ranges stay those to the true anchors. An
    /// error for another count than the anchors' or a non-finite place.
    pub fn set_surveyed(&mut self, surveyed: &[Point2<f64>]) -> Result<(), SensorError> {
        require(
            surveyed.len() == self.anchors.len(),
            SENSOR,
            "surveyed",
            surveyed.len() as f64,
            "as many surveyed places as anchors",
        )?;
        finite_places("surveyed", surveyed)?;
        self.surveyed = surveyed.to_vec();
        Ok(())
    }

    /// Switches an anchor off or on (fault `AnchorOutage`); unknown indices are ignored.
    pub fn set_anchor_enabled(&mut self, anchor: usize, enabled: bool) {
        if let Some(e) = self.enabled.get_mut(anchor) {
            *e = enabled;
        }
    }

    /// Adds a constant bias to one anchor's ranges (fault `NlosBurst`), m; 0 clears it.
    pub fn set_extra_bias_m(&mut self, anchor: usize, bias_m: f64) {
        if let Some(b) = self.extra_bias_m.get_mut(anchor) {
            *b = bias_m;
        }
    }

    /// One ranging cycle at the true state `truth` through `geometry`: the ranges and the
    /// location engine's fix (`t_meas_us = truth.t_us`, `t_us = t_meas_us + latency_us`).
    pub fn measure<G: Geometry>(&mut self, truth: &GroundTruth, geometry: &G) -> UwbMeasurement {
        let tag = truth.position_m;
        let mut ranges = Vec::with_capacity(self.anchors.len());
        for (i, &anchor) in self.anchors.iter().enumerate() {
            // This anchor's draws at this instant: the same whatever the rate, the other
            // anchors or an outage.
            let rng = &mut self.keyed.draws(truth.t_us, i as u64);
            let (n_range, n_gap, u_drop, n_spread): (f64, f64, f64, f64) = (
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
                rng.random(),
                rng.sample(StandardNormal),
            );
            // The NLOS factor of this anchor's path from here, when it belongs to the place:
            // evaluated at the first crossing (a clear path needs none).
            let (field, spread) = (self.multipath[i], self.p.multipath_sample_spread);
            let mut place: Option<f64> = None;
            let d = (anchor - tag).norm();
            let (mut bias, mut var, mut keep, mut atten, mut crossed) = (
                0.0,
                self.p.sigma_los_m.powi(2),
                1.0 - self.p.los_dropout_probability,
                0.0,
                false,
            );
            geometry.crossings(anchor, tag, &mut |material, thickness_m| {
                let c = Crossing::of(material, thickness_m);
                let e: f64 = match field {
                    Some(f) => {
                        *place.get_or_insert_with(|| f.at(tag) * (1.0 + spread * n_spread).max(0.0))
                    }
                    None => rng.sample(Exp1),
                };
                bias += c.bias_mean_m * e;
                var += c.sigma_m.powi(2);
                keep *= 1.0 - c.dropout_probability;
                atten += c.attenuation_db;
                crossed = true;
            });
            // The link is out while its fade level reaches the share it keeps: the level
            // of this slot's outage chain, or this cycle's own draw.
            let level = self
                .outage
                .map_or(u_drop, |c| c.level_at(i as u64, truth.t_us));
            if !self.enabled[i] || level >= keep {
                continue;
            }
            let level = self.p.rx_level_dbm(d, atten);
            if self.p.level_bias {
                bias += level_bias_m(self.p.prf, level);
            }
            let raw = d + bias + self.offset_m[i] + self.extra_bias_m[i] + var.sqrt() * n_range;
            let range_m = if self.p.quantum_m > 0.0 {
                crate::round(raw / self.p.quantum_m) * self.p.quantum_m
            } else {
                raw
            };
            let first_path_gap_db =
                self.p.los_first_path_gap_db + atten + self.p.first_path_gap_sigma_db * n_gap;
            ranges.push(AnchorRange {
                anchor: i,
                range_m: range_m.max(0.0),
                nlos: crossed,
                first_path_gap_db,
                rx_level_dbm: level,
                true_range_m: d,
                nlos_suspected: first_path_gap_db > self.p.nlos_gap_threshold_db,
            });
        }
        let fix = self.locate(truth.t_us, &ranges);
        UwbMeasurement { ranges, fix }
    }

    /// Weighted Gauss–Newton over the `used` (range, weight) pairs from `start`: the position,
    /// the information matrix JᵀWJ and the χ² of the residuals (`None` when singular).
    fn solve(
        &self,
        start: Vector2<f64>,
        used: &[(&AnchorRange, f64)],
    ) -> Option<(Vector2<f64>, Matrix2<f64>, f64)> {
        let mut x = start;
        let mut jtwj = Matrix2::zeros();
        let mut chi2 = 0.0;
        for _ in 0..10 {
            jtwj = Matrix2::zeros();
            let mut jtwr = Vector2::zeros();
            chi2 = 0.0;
            for &(r, w) in used {
                let diff = x - self.surveyed[r.anchor].coords;
                let dist = diff.norm().max(1e-9);
                let u = diff / dist;
                let residual = dist - r.range_m;
                jtwj += u * u.transpose() * w;
                jtwr += u * (residual * w);
                chi2 += w * residual * residual;
            }
            let step = jtwj.try_inverse()? * jtwr;
            x -= step;
            if step.norm_squared() < 1e-12 {
                break;
            }
        }
        Some((x, jtwj, chi2))
    }

    /// The location engine: weighted Gauss–Newton least squares from the previous fix (or
    /// the anchors' centroid). Ranges the first-path power gap flags as NLOS are left out
    /// while three others remain, and otherwise weighted by `sigma_nlos_suspected_m`. The
    /// covariance is (JᵀWJ)⁻¹ scaled up by the residuals' χ² per degree of freedom when they
    /// exceed the noise model (an undetected NLOS range then shows in the covariance);
    /// velocity by differencing. `t_us` is the cycle's measurement time, µs; the ranges'
    /// anchors index the surveyed places. [`Dwm1001::measure`] runs it on its own ranges; a
    /// replay runs it on recorded ones.
    pub fn locate(&mut self, t_us: u64, ranges: &[AnchorRange]) -> Option<UwbFix<f64>> {
        let clear = ranges.iter().filter(|r| !r.nlos_suspected).count();
        let used: Vec<(&AnchorRange, f64)> = ranges
            .iter()
            .filter(|r| clear < 3 || !r.nlos_suspected)
            .map(|r| (r, self.p.range_weight(r.nlos_suspected)))
            .collect();
        if used.len() < 3 {
            return None;
        }
        // Gauss–Newton from the previous fix and from the anchors' centroid, keeping the better
        // fit: started from the previous fix alone, the engine can stay in a mirror-image
        // minimum outside the room after one poorly conditioned fix (regression test
        // `uwb_fix_does_not_stay_outside_the_room`).
        let centroid = self.surveyed.iter().map(|a| a.coords).sum::<Vector2<f64>>()
            / self.surveyed.len() as f64;
        let from_centroid = self.solve(centroid, &used);
        let (x, jtwj, chi2) = match (
            self.last.and_then(|(_, p, _)| self.solve(p, &used)),
            from_centroid,
        ) {
            (Some(a), Some(b)) => {
                if b.2 < a.2 - 1e-9 * (1.0 + a.2) {
                    b
                } else {
                    a
                }
            }
            (a, b) => a.or(b)?,
        };
        if !(x.x.is_finite() && x.y.is_finite()) {
            return None;
        }
        // χ² of the last iteration (at the converged x to first order), n − 2 degrees of freedom.
        let dof = used.len() as f64 - 2.0;
        let cov = jtwj.try_inverse()? * (chi2 / dof).max(1.0);
        let (velocity_mps, velocity_var) = match self.last {
            Some((t0, p0, c0))
                if t_us > t0 && (t_us - t0) as f64 * 1e-6 <= self.p.max_velocity_gap_s =>
            {
                let dt = (t_us - t0) as f64 * 1e-6;
                let vc = (cov + c0) / (dt * dt);
                ((x - p0) / dt, Vector2::new(vc[(0, 0)], vc[(1, 1)]))
            }
            _ => (
                Vector2::zeros(),
                Vector2::repeat(self.p.unknown_velocity_var_m2ps2),
            ),
        };
        self.last = Some((t_us, x, cov));
        Some(UwbFix {
            t_us: t_us + self.p.latency_us,
            t_meas_us: t_us,
            position_m: x,
            velocity_mps,
            position_var_m2: Vector2::new(cov[(0, 0)], cov[(1, 1)]),
            velocity_var_m2ps2: velocity_var,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Material, Polygon, Scene, Segment};

    fn square() -> Vec<Point2<f64>> {
        vec![
            Point2::new(0.0, 0.0),
            Point2::new(10.0, 0.0),
            Point2::new(10.0, 10.0),
            Point2::new(0.0, 10.0),
        ]
    }

    fn truth(x: f64, y: f64, t_us: u64) -> GroundTruth {
        GroundTruth {
            t_us,
            position_m: Point2::new(x, y),
            heading_rad: 0.0,
            velocity_mps: Vector2::zeros(),
            accel_body_mps2: Vector2::zeros(),
            yaw_rate_radps: 0.0,
        }
    }

    fn clean() -> Dwm1001Params {
        Dwm1001Params::unbiased()
    }

    /// GDOP = √trace((HᵀH)⁻¹), H the unit line-of-sight vectors (closed form per geometry).
    fn gdop(anchors: &[Point2<f64>], tag: Point2<f64>) -> f64 {
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for a in anchors {
            let u = (tag - a).normalize();
            sxx += u.x * u.x;
            sxy += u.x * u.y;
            syy += u.y * u.y;
        }
        ((sxx + syy) / (sxx * syy - sxy * sxy)).sqrt()
    }

    fn rmse(
        p: Dwm1001Params,
        anchors: &[Point2<f64>],
        scene: &Scene,
        tag: (f64, f64),
        n: u64,
    ) -> f64 {
        let mut uwb = Dwm1001::new(p, anchors, 11, 11).unwrap();
        let sum: f64 = (0..n)
            .map(|k| {
                let fix = uwb
                    .measure(&truth(tag.0, tag.1, k * 100_000), scene)
                    .fix
                    .unwrap();
                (fix.position_m - Vector2::new(tag.0, tag.1)).norm_squared()
            })
            .sum();
        (sum / n as f64).sqrt()
    }

    #[test]
    fn position_rmse_is_gdop_times_sigma_inside_and_outside_the_hull() {
        let p = clean();
        let sigma = (p.sigma_los_m.powi(2) + p.quantum_m.powi(2) / 12.0).sqrt();
        let anchors = square();
        let scene = Scene::default();
        let inside = (5.0, 5.0);
        let outside = (25.0, 5.0);
        let r_in = rmse(p, &anchors, &scene, inside, 3000);
        let r_out = rmse(p, &anchors, &scene, outside, 3000);
        let e_in = sigma * gdop(&anchors, Point2::new(inside.0, inside.1));
        let e_out = sigma * gdop(&anchors, Point2::new(outside.0, outside.1));
        assert!((gdop(&anchors, Point2::new(5.0, 5.0)) - 1.0).abs() < 1e-12); // HᵀH = 2I at the centre
        assert!((r_in / e_in - 1.0).abs() < 0.2, "inside: {r_in} vs {e_in}");
        assert!(
            (r_out / e_out - 1.0).abs() < 0.2,
            "outside: {r_out} vs {e_out}"
        );
        assert!(
            r_out > 1.5 * r_in,
            "outside {r_out} should exceed inside {r_in}"
        );
    }

    #[test]
    fn reported_covariance_is_gdop_based() {
        let p = clean();
        let mut uwb = Dwm1001::new(p, &square(), 3, 3).unwrap();
        let fix = uwb
            .measure(&truth(5.0, 5.0, 0), &Scene::default())
            .fix
            .unwrap();
        let sigma2 = p.sigma_los_m.powi(2) + p.quantum_m.powi(2) / 12.0;
        // At the centre of the square HᵀH ≈ 2I: each axis has σ²/2.
        assert!(
            (fix.position_var_m2.x / (sigma2 / 2.0) - 1.0).abs() < 0.02,
            "{}",
            fix.position_var_m2.x
        );
        assert_eq!(fix.t_meas_us, 0);
        assert_eq!(fix.t_us, p.latency_us);
    }

    /// The mean range error to `anchor` from (5, 5) over `n` seeds: over realizations of the
    /// multipath field, whose value at one place is the same every cycle.
    fn mean_error(scene: &Scene, anchor: usize, n: u64) -> f64 {
        let mut errors = Vec::new();
        for k in 0..n {
            let mut uwb = Dwm1001::new(clean(), &square(), k, k).unwrap();
            let m = uwb.measure(&truth(5.0, 5.0, 100_000), scene);
            errors.extend(
                m.ranges
                    .iter()
                    .filter(|r| r.anchor == anchor)
                    .map(|r| r.range_m - r.true_range_m),
            );
        }
        errors.iter().sum::<f64>() / errors.len() as f64
    }

    /// The NLOS bias belongs to the place: at one spot behind wood, 500 cycles spread by the
    /// per-cycle spread (10 % of the bias) and the 5 cm LOS noise, not by the exponential's
    /// σ = mean (0.2 m) that a fresh draw every cycle gives.
    #[test]
    fn the_nlos_bias_repeats_in_place_unless_the_field_is_off() {
        let c = Point2::new(2.5, 2.5);
        let wood = Scene {
            polygons: vec![Polygon {
                points: [(-0.15, -0.15), (0.15, -0.15), (0.15, 0.15), (-0.15, 0.15)]
                    .map(|(x, y)| c + Vector2::new(x, y))
                    .to_vec(),
                material: Material::Wood,
            }],
            ..Scene::default()
        };
        let spread = |p: Dwm1001Params| {
            let mut uwb = Dwm1001::new(p, &square(), 9, 9).unwrap();
            let e: Vec<f64> = (1..=500)
                .filter_map(|k| {
                    let m = uwb.measure(&truth(5.0, 5.0, k * 100_000), &wood);
                    m.ranges.iter().find(|r| r.anchor == 0).map(|r| r.range_m)
                })
                .collect();
            let mean = e.iter().sum::<f64>() / e.len() as f64;
            (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / e.len() as f64).sqrt()
        };
        let sigma_m = Material::Wood.props().uwb_nlos_bias_mean_m;
        let in_place = spread(clean());
        let fresh = spread(Dwm1001Params {
            multipath_correlation_m: 0.0,
            ..clean()
        });
        assert!(in_place < 0.5 * sigma_m, "in place: σ {in_place} m");
        assert!(fresh > 0.8 * sigma_m, "fresh draws: σ {fresh} m");
    }

    /// A person standing on the line of sight from the tag (5, 5) to anchor 0 (0, 0): that
    /// anchor's ranges are dropped or biased long by the Person row of the material table,
    /// the other anchors' ranges are exactly those without the person (same keyed draws).
    #[test]
    fn a_person_on_the_line_of_sight_shadows_only_that_anchor() {
        use crate::moving::{Moving, WithMovers};
        let scene = Scene::default();
        let movers = [Moving::person(
            Point2::new(2.5, 2.5),
            0.25,
            Vector2::zeros(),
        )];
        let with = WithMovers {
            fixed: &scene,
            movers: &movers,
        };
        let props = Material::Person.props();
        for (p, field) in [
            (clean(), "in place"),
            (
                Dwm1001Params {
                    multipath_correlation_m: 0.0,
                    ..clean()
                },
                "fresh",
            ),
        ] {
            let (mut bare, mut shadowed) = (
                Dwm1001::new(p, &square(), 5, 5).unwrap(),
                Dwm1001::new(p, &square(), 5, 5).unwrap(),
            );
            let (mut shift, mut kept, mut dropped) = (0.0, 0usize, 0usize);
            let n = 4000u64;
            for k in 1..=n {
                let truth = truth(5.0, 5.0, k * 100_000);
                let a = bare.measure(&truth, &scene);
                let b = shadowed.measure(&truth, &with);
                let others = |m: &UwbMeasurement| -> Vec<AnchorRange> {
                    m.ranges.iter().filter(|r| r.anchor != 0).copied().collect()
                };
                assert_eq!(others(&a), others(&b), "{field}: cycle {k}");
                let clear = a.ranges.iter().find(|r| r.anchor == 0).unwrap();
                assert!(!clear.nlos);
                match b.ranges.iter().find(|r| r.anchor == 0) {
                    Some(r) => {
                        assert!(r.nlos);
                        assert!(
                            (r.first_path_gap_db
                                - clear.first_path_gap_db
                                - props.uwb_attenuation_db)
                                .abs()
                                < 1e-9
                        );
                        shift += r.range_m - clear.range_m;
                        kept += 1;
                    }
                    None => dropped += 1,
                }
            }
            let mean = shift / kept as f64;
            let drop_rate = dropped as f64 / n as f64;
            eprintln!("{field}: mean shift {mean} m, dropped {drop_rate}");
            assert!(
                (drop_rate - props.uwb_dropout_probability).abs() < 0.02,
                "{field}: dropped {drop_rate}"
            );
            assert!(mean > 0.0, "{field}: mean shift {mean} m");
            if field == "fresh" {
                // Exponential bias of the configured mean (the 0.5 m chord counts as the
                // 0.3 m nominal body): 4000 draws, σ_mean ≈ 0.18/√3600 = 3 mm.
                assert!(
                    (mean / props.uwb_nlos_bias_mean_m - 1.0).abs() < 0.1,
                    "{field}: mean shift {mean} m"
                );
            }
        }
    }

    #[test]
    fn wooden_obstacle_shifts_its_range_by_the_configured_mean_bias() {
        // A 0.3 m × 0.3 m wooden block on the line from the tag (5, 5) to anchor 0 (0, 0).
        let c = Point2::new(2.5, 2.5);
        let block = Polygon {
            points: vec![
                c + Vector2::new(-0.15, -0.15),
                c + Vector2::new(0.15, -0.15),
                c + Vector2::new(0.15, 0.15),
                c + Vector2::new(-0.15, 0.15),
            ],
            material: Material::Wood,
        };
        let wood = Scene {
            polygons: vec![block],
            ..Scene::default()
        };
        let shift = mean_error(&wood, 0, 20_000) - mean_error(&Scene::default(), 0, 20_000);
        let expected = Material::Wood.props().uwb_nlos_bias_mean_m;
        assert!(
            (shift / expected - 1.0).abs() < 0.1,
            "shift {shift} vs configured {expected}"
        );
        // The other anchors are unaffected.
        assert!(mean_error(&wood, 2, 5000).abs() < 0.005);
    }

    /// A concrete wall across the line of sight from the tag at (5, 5) to anchor 0 (0, 0).
    fn concrete_before_anchor_0() -> Scene {
        Scene {
            segments: vec![Segment {
                a: Point2::new(2.0, -1.0),
                b: Point2::new(-1.0, 2.0),
                material: Material::Concrete,
            }],
            ..Scene::default()
        }
    }

    #[test]
    fn concrete_wall_is_flagged_nlos() {
        let wall = concrete_before_anchor_0();
        let p = Dwm1001Params::default();
        let mut uwb = Dwm1001::new(p, &square(), 9, 9).unwrap();
        let (mut flagged, mut total) = (0, 0);
        let n = 4000;
        for k in 0..n {
            for r in uwb.measure(&truth(5.0, 5.0, k * 100_000), &wall).ranges {
                if r.anchor == 0 {
                    assert!(r.nlos);
                    total += 1;
                    flagged += usize::from(r.nlos_suspected);
                } else {
                    assert!(!r.nlos);
                }
            }
        }
        assert!(flagged as f64 > 0.95 * total as f64, "{flagged}/{total}");
        // The link keeps 0.99 (LOS) × 0.7 (the concrete crossing) of the time. The outage
        // chain sampled every 100 ms is a two-state chain with λ = exp(−0.1 s/τ), so the
        // kept share has σ = √(π(1 − π)/n · (1 + λ)/(1 − λ)).
        let keep = (1.0 - p.los_dropout_probability)
            * (1.0 - Material::Concrete.props().uwb_dropout_probability);
        let lambda = (-0.1 / p.outage_coherence_s).exp();
        let sigma = (keep * (1.0 - keep) / n as f64 * (1.0 + lambda) / (1.0 - lambda)).sqrt();
        let kept = total as f64 / n as f64;
        assert!(
            (kept - keep).abs() < 4.0 * sigma,
            "kept {kept} vs {keep} (σ {sigma})"
        );
    }

    #[test]
    fn fewer_than_three_ranges_give_no_fix() {
        let mut uwb = Dwm1001::new(clean(), &square(), 1, 1).unwrap();
        uwb.set_anchor_enabled(1, false);
        let three = uwb.measure(&truth(5.0, 5.0, 0), &Scene::default());
        assert_eq!(three.ranges.len(), 3);
        assert!(three.fix.is_some());
        uwb.set_anchor_enabled(2, false);
        let two = uwb.measure(&truth(5.0, 5.0, 100_000), &Scene::default());
        assert_eq!(two.ranges.len(), 2);
        assert!(two.fix.is_none());
    }

    #[test]
    fn velocity_from_successive_fixes() {
        let mut uwb = Dwm1001::new(clean(), &square(), 2, 2).unwrap();
        let mut last = None;
        let mut sum = Vector2::zeros();
        for k in 0..200u64 {
            let x = 3.0 + 0.1 * k as f64 * 0.1; // 0.1 m/s along x at 10 Hz
            let fix = uwb
                .measure(&truth(x, 5.0, k * 100_000), &Scene::default())
                .fix
                .unwrap();
            if k > 0 {
                sum += fix.velocity_mps;
            }
            last = Some(fix);
        }
        let mean = sum / 199.0;
        assert!((mean.x - 0.1).abs() < 0.01 && mean.y.abs() < 0.01, "{mean}");
        assert!(last.unwrap().velocity_var_m2ps2.x < 1.0);
    }

    #[test]
    fn level_bias_is_aps011_at_every_tabulated_point_and_held_beyond() {
        // APS011 Table 2, 64 MHz PRF, cm at −93, −91, …, −61 dBm.
        let table_cm = [
            8.1, 7.6, 7.1, 6.2, 4.9, 4.2, 3.5, 2.1, 0.0, -2.7, -5.1, -6.9, -8.2, -9.3, -10.0,
            -10.5, -11.0,
        ];
        for (k, cm) in table_cm.iter().enumerate() {
            let dbm = -93.0 + 2.0 * k as f64;
            assert!(
                (level_bias_m(Prf::Mhz64, dbm) - cm / 100.0).abs() < 1e-12,
                "{dbm} dBm"
            );
        }
        // Halfway between −77 and −75 dBm: (0.0 − 2.7)/2 cm.
        assert!((level_bias_m(Prf::Mhz64, -76.0) + 0.0135).abs() < 1e-12);
        assert_eq!(level_bias_m(Prf::Mhz64, -120.0), 0.081);
        assert_eq!(level_bias_m(Prf::Mhz64, -40.0), -0.110);
        // 16 MHz: APS011's end points.
        assert_eq!(level_bias_m(Prf::Mhz16, -93.0), 0.110);
        assert_eq!(level_bias_m(Prf::Mhz16, -61.0), -0.198);
    }

    /// A clock offset beyond any IEEE 802.15.4 UWB crystal's, or an EIRP no DW1000 gives, is
    /// refused by name and value; the defaults and the bounds themselves pass.
    #[test]
    fn clock_offset_and_eirp_are_physically_bounded() {
        let with = |clock_offset_ppm, tx_eirp_dbm| Dwm1001Params {
            tx_eirp_dbm,
            clock_offset_ppm,
            ..Dwm1001Params::default()
        };
        assert_eq!(Dwm1001Params::default().validate(), Ok(()));
        assert_eq!(with(100.0, 0.0).validate(), Ok(()));
        assert_eq!(with(0.0, -60.0).validate(), Ok(()));
        for (p, name, bad) in [
            (with(1e6, -14.3), "clock_offset_ppm", 1e6),
            (with(-0.1, -14.3), "clock_offset_ppm", -0.1),
            (with(f64::NAN, -14.3), "clock_offset_ppm", f64::NAN),
            (with(0.1, 30.0), "tx_eirp_dbm", 30.0),
            (with(0.1, -200.0), "tx_eirp_dbm", -200.0),
        ] {
            let err = p.validate().unwrap_err();
            let SensorError::InvalidParameter { field, value, .. } = err.clone();
            assert!(
                field == name && (value == bad || value.is_nan() && bad.is_nan()),
                "{err}"
            );
            assert!(
                err.to_string().contains(&format!("`{name}` = {bad}")),
                "{err}"
            );
        }
    }

    #[test]
    fn extra_bias_fault_shifts_range() {
        let scene = Scene::default();
        let mut a = Dwm1001::new(clean(), &square(), 4, 4).unwrap();
        let mut b = Dwm1001::new(clean(), &square(), 4, 4).unwrap();
        b.set_extra_bias_m(3, 0.5);
        let ra = a.measure(&truth(5.0, 5.0, 0), &scene).ranges;
        let rb = b.measure(&truth(5.0, 5.0, 0), &scene).ranges;
        assert!((rb[3].range_m - ra[3].range_m - 0.5).abs() < 0.005);
        assert_eq!(ra[0].range_m, rb[0].range_m);
    }

    #[test]
    fn the_location_engine_solves_against_the_surveyed_anchors() {
        // Every anchor surveyed 10 cm east of where it is: the ranges are the true ones, so
        // the fix comes out 10 cm east of the tag, the shift of the whole constellation.
        let (scene, tag) = (Scene::default(), Point2::new(4.0, 6.0));
        let p = Dwm1001Params {
            sigma_los_m: 1e-6,
            quantum_m: 0.0,
            ..clean()
        };
        let mut uwb = Dwm1001::new(p, &square(), 5, 5).unwrap();
        let surveyed: Vec<Point2<f64>> = square()
            .iter()
            .map(|a| a + Vector2::new(0.1, 0.0))
            .collect();
        uwb.set_surveyed(&surveyed).unwrap();
        let truth = GroundTruth {
            t_us: 1_000_000,
            position_m: tag,
            heading_rad: 0.0,
            velocity_mps: Vector2::zeros(),
            accel_body_mps2: Vector2::zeros(),
            yaw_rate_radps: 0.0,
        };
        let m = uwb.measure(&truth, &scene);
        let fix = m.fix.unwrap().position_m;
        assert!((fix - Vector2::new(4.1, 6.0)).norm() < 1e-4, "fix {fix}");
        for r in &m.ranges {
            assert!((r.range_m - (square()[r.anchor] - tag).norm()).abs() < 1e-4);
        }
        assert!(uwb.set_surveyed(&surveyed[..3]).is_err());
    }

    /// Noise-free ranges from (5, 5): the constant errors alone.
    fn constant_errors(p: Dwm1001Params, seed: u64, site_key: u64) -> Vec<f64> {
        let p = Dwm1001Params {
            sigma_los_m: 1e-9,
            quantum_m: 0.0,
            ..p
        };
        let mut uwb = Dwm1001::new(p, &square(), seed, site_key).unwrap();
        let m = uwb.measure(&truth(5.0, 5.0, 0), &Scene::default());
        m.ranges
            .iter()
            .map(|r| r.range_m - r.true_range_m)
            .collect()
    }

    /// Anchor delays belong to the site, the tag's to the run: between two runs at one site
    /// every range moves by the same (the tag's) amount; between two sites with one run seed
    /// the anchors' differences change. Over 2000 (site, run) pairs each range error has
    /// σ = √2·σ_delay (anchor + tag) and two ranges correlate by ½ (the shared tag), within
    /// 4σ of their sampling errors (σ/√(2n) and 1/√n).
    #[test]
    fn antenna_delays_belong_to_the_anchors_site_and_the_tags_run() {
        let p = Dwm1001Params {
            antenna_delay_sigma_m: 0.01,
            ..clean()
        };
        let (a, b, c) = (
            constant_errors(p, 1, 7),
            constant_errors(p, 2, 7),
            constant_errors(p, 1, 8),
        );
        let tag_shift = b[0] - a[0];
        assert!(tag_shift.abs() > 1e-4);
        for i in 1..4 {
            assert!((b[i] - a[i] - tag_shift).abs() < 1e-7, "anchor {i}");
        }
        assert!(((c[1] - c[0]) - (a[1] - a[0])).abs() > 1e-4);
        let n = 2000u64;
        let e: Vec<Vec<f64>> = (0..n).map(|k| constant_errors(p, k, 10_000 + k)).collect();
        let nf = n as f64;
        let mean = |i: usize| e.iter().map(|v| v[i]).sum::<f64>() / nf;
        let (m0, m1) = (mean(0), mean(1));
        let var0 = e.iter().map(|v| (v[0] - m0).powi(2)).sum::<f64>() / nf;
        let var1 = e.iter().map(|v| (v[1] - m1).powi(2)).sum::<f64>() / nf;
        let cov = e.iter().map(|v| (v[0] - m0) * (v[1] - m1)).sum::<f64>() / nf;
        let sigma = 2f64.sqrt() * p.antenna_delay_sigma_m;
        assert!(
            (var0.sqrt() - sigma).abs() < 4.0 * sigma / (2.0 * nf).sqrt(),
            "σ {} vs {sigma}",
            var0.sqrt()
        );
        let r = cov / (var0 * var1).sqrt();
        assert!((r - 0.5).abs() < 4.0 / nf.sqrt(), "correlation {r}");
    }

    /// Away from the calibration temperature every range is longer by the drift × ΔT
    /// (DW1000 user manual: 2.15 mm/°C), all else the same draws.
    #[test]
    fn temperature_drift_lengthens_every_range_by_the_manuals_rate() {
        let p = Dwm1001Params::default();
        let warm = Dwm1001Params {
            temperature_c: p.calibration_temperature_c + 15.0,
            ..p
        };
        let (cold, hot) = (constant_errors(p, 3, 3), constant_errors(warm, 3, 3));
        for (c, h) in cold.iter().zip(&hot) {
            assert!((h - c - 15.0 * 0.00215).abs() < 1e-7, "{c} → {h}");
        }
    }

    /// One anchor surveyed δ off where it stands moves the fix by the linearised amount
    /// Δx = (HᵀH)⁻¹ u₀ (u₀·δ), H the unit vectors from the anchors to the tag: at the centre
    /// of the square HᵀH = 2I, so anchor 0 at (0, 0) surveyed 10 cm east moves the fix by
    /// ½·(u₀·δ)·u₀ = (2.5, 2.5) cm; the neglected second order is |δ|²/d ≈ 1.4 mm.
    #[test]
    fn a_survey_offset_moves_the_fix_by_the_closed_form_amount() {
        let p = Dwm1001Params {
            sigma_los_m: 1e-6,
            quantum_m: 0.0,
            ..clean()
        };
        let tag = Point2::new(5.0, 5.0);
        let delta = Vector2::new(0.1, 0.0);
        let mut uwb = Dwm1001::new(p, &square(), 5, 5).unwrap();
        let mut surveyed = square();
        surveyed[0] += delta;
        uwb.set_surveyed(&surveyed).unwrap();
        let fix = uwb.measure(&truth(tag.x, tag.y, 0), &Scene::default()).fix;
        let u0 = (tag - square()[0]).normalize();
        let expected = u0 * (u0.dot(&delta) / 2.0);
        let moved = fix.unwrap().position_m - tag.coords;
        assert!(
            (moved - expected).norm() < 2e-3,
            "moved {moved}, expected {expected}"
        );
    }

    /// Outages are bursts of the link's chain, and they belong to the instant: behind a
    /// concrete wall (kept share 0.99 × 0.7) a range lost at t is lost again 100 ms later
    /// with P = π + (1 − π)·exp(−0.1 s/τ) (the two-state chain's n-step law), not π, and a run
    /// at 5 Hz loses exactly the ranges a run at 10 Hz loses at the instants both sample.
    #[test]
    fn outages_come_in_bursts_that_the_sampling_rate_does_not_change() {
        let wall = concrete_before_anchor_0();
        let p = Dwm1001Params::default();
        let run = |period_us: u64| {
            let mut uwb = Dwm1001::new(p, &square(), 4, 4).unwrap();
            (0..600_000_000 / period_us)
                .map(|k| {
                    let t = k * period_us;
                    let m = uwb.measure(&truth(5.0, 5.0, t), &wall);
                    (t, m.ranges.iter().any(|r| r.anchor == 0))
                })
                .collect::<Vec<_>>()
        };
        let (fast, slow) = (run(100_000), run(200_000));
        for &(t, kept) in &slow {
            assert_eq!(fast[(t / 100_000) as usize], (t, kept), "at {t} µs");
        }
        let pi = 1.0
            - (1.0 - p.los_dropout_probability)
                * (1.0 - Material::Concrete.props().uwb_dropout_probability);
        let pairs: Vec<bool> = fast
            .windows(2)
            .filter(|w| !w[0].1)
            .map(|w| !w[1].1)
            .collect();
        let m = pairs.len() as f64;
        let again = pairs.iter().filter(|&&b| b).count() as f64 / m;
        let expected = pi + (1.0 - pi) * (-0.1 / p.outage_coherence_s).exp();
        assert!(
            (again - expected).abs() < 4.0 * (expected * (1.0 - expected) / m).sqrt(),
            "P(out | out 100 ms before) {again} vs {expected} ({m} outages)"
        );
    }
}
