//! TI AWR1843 77–81 GHz FMCW radar (AWR1843 datasheet SWRS222; mmWave SDK demo output
//! format), and the radar localization the host runs on its point clouds: Doppler
//! ego-velocity and map matching.
//!
//! Synthesis, [`Awr1843::cloud`]: a fan of rays over the field of view is intersected with
//! the map; each first hit is detected with the probability a CFAR detector has at its SNR
//! (Swerling I: `P_d = P_fa^(1/(1+SNR))`, Richards, "Fundamentals of Radar Signal Processing"
//! §6.3), the SNR from the radar equation for an extended surface (`∝ reflectivity · cosⁿθ /
//! R³`); range and Doppler are reported on their FFT bins as the SDK demo does, with
//! Cramér–Rao noise `0.551·bin/√SNR` (single-tone frequency estimation); azimuth noise from
//! the angular resolution and SNR plus a calibration floor; returns from neighbouring rays in
//! one range bin merge into one point; specular double bounces give ghosts beyond walls;
//! sparse clutter. Its [`RadarCloud`] holds what a real AWR1843 reports per point (range,
//! azimuth, Doppler, SNR), and the ground truth of which points are ghosts.
//!
//! Processing, [`RadarLocalizer::process`]: on any [`RadarCloud`], simulated or from a real
//! radar, with each point's noise from the part's documented model ([`Awr1843Params`]) at its
//! reported SNR and azimuth; it never reads the ground truth.

mod localize;
mod map;
mod mount;

pub use localize::{MatchSummary, RadarLocalizer, RadarProcessingParams};
pub use mount::{MountPose, RadarMount};

use feel_fusion::RadarFix;
use nalgebra::{Matrix2, Point2, Vector2};
use rand::RngExt;
use rand_distr::{Exp1, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{SensorError, latency, non_negative, positive, probability, require};
use crate::floor;
use crate::geometry::{Material, NearestHit, Scene};
use crate::moving::Moving;
use crate::rng::{Draws, Keyed};
use crate::truth::GroundTruth;
use map::{Fan, FanCast, FanHit, RadarMap};

/// The sensor name in parameter errors, of the part and of its processing.
const SENSOR: &str = "awr1843";

/// Largest `snr_1m_db`, dB: the receiver's 12-bit ADC (74 dB) plus the coherent gain of the
/// default frame (256 samples × 64 chirps × 8 antennas, 51 dB) give about 125 dB, and no
/// chirp profile adds 75 dB more; it also keeps 10^(dB/10) finite.
const MAX_SNR_1M_DB: f64 = 200.0;

/// Cramér–Rao factor of single-tone frequency estimation in FFT bins: √12/(2π) per
/// √(post-FFT SNR) (Kay, "Fundamentals of Statistical Signal Processing I", §3.11).
const CRLB_BIN_FACTOR: f64 = 0.551;

/// The part's documented range and azimuth noise, from which the synthesis draws and by which
/// the processing weights: range σ_r = 0.551·Δr/√SNR, reported on bins of Δr (variance
/// σ_r² + Δr²/12); azimuth σ² = floor² + (0.551·res/c)²/SNR, reported on the angle-FFT grid
/// (variance + (g/c)²/12), with res = 2/N the Rayleigh resolution of N virtual antennas and
/// g = 2/N_fft the grid, both in sin φ, so both widen as 1/c, c = max(cos φ, 0.2), off
/// boresight (c = 1 with `off_boresight_widening` off). The processing's weights add
/// (res/c)²/12 when the part merges cells: a merged point's power-weighted angle lies
/// anywhere in its cell.
#[derive(Clone, Copy, Debug)]
struct NoiseModel {
    /// Range resolution Δr, m.
    range_resolution_m: f64,
    /// Azimuth resolution at boresight 2/N, rad (in sin φ).
    azimuth_resolution_rad: f64,
    /// Azimuth calibration floor², rad².
    azimuth_floor2: f64,
    /// Variance of the angle-FFT grid at boresight g²/12, rad² (0 without the grid).
    grid_var_rad2: f64,
    /// Variance of a merged point's angle within its cell at boresight res²/12, rad² (0
    /// without cell merging).
    merge_var_rad2: f64,
    /// Whether resolution and grid widen as 1/cos φ.
    widening: bool,
}

/// The azimuth noise terms at one azimuth (see [`NoiseModel`]), rad².
#[derive(Clone, Copy, Debug, PartialEq)]
struct AzimuthTerms {
    /// floor², plus (g/c)²/12 for a reported point.
    floor2: f64,
    /// (0.551·res/c)², to be divided by the SNR.
    crlb2: f64,
    /// (res/c)²/12 of a merged cell, for the host's weights (0 in what the synthesis draws).
    cell2: f64,
}

impl NoiseModel {
    fn new(p: &Awr1843Params) -> Self {
        let grid = if p.angle_fft_bins == 0 {
            0.0
        } else {
            2.0 / f64::from(p.angle_fft_bins)
        };
        Self {
            range_resolution_m: p.range_resolution_m,
            azimuth_resolution_rad: p.azimuth_resolution_rad(),
            azimuth_floor2: p.azimuth_floor_deg.to_radians().powi(2),
            grid_var_rad2: grid * grid / 12.0,
            merge_var_rad2: if p.merge_cells {
                p.azimuth_resolution_rad().powi(2) / 12.0
            } else {
                0.0
            },
            widening: p.off_boresight_widening,
        }
    }

    /// Range σ before the bins, m, at `inv_sqrt_snr` = 1/√SNR (linear).
    #[inline]
    fn range_sigma_m(&self, inv_sqrt_snr: f64) -> f64 {
        CRLB_BIN_FACTOR * self.range_resolution_m * inv_sqrt_snr
    }

    /// Variance of the reported (binned) range, m², for the σ `sigma_r_m` before the bins.
    #[inline]
    fn range_var_m2(&self, sigma_r_m: f64) -> f64 {
        let dr = self.range_resolution_m;
        sigma_r_m * sigma_r_m + dr * dr / 12.0
    }

    /// (1/c)², the widening off boresight at an azimuth of cosine `cos_azimuth`.
    #[inline]
    fn widen2(&self, cos_azimuth: f64) -> f64 {
        if self.widening {
            1.0 / cos_azimuth.max(0.2).powi(2)
        } else {
            1.0
        }
    }

    /// The azimuth noise terms a detection's estimate carries at an azimuth of cosine
    /// `cos_azimuth`, before the part puts it on the angle-FFT grid: what the synthesis draws.
    #[inline]
    fn azimuth_terms(&self, cos_azimuth: f64) -> AzimuthTerms {
        AzimuthTerms {
            floor2: self.azimuth_floor2,
            crlb2: (CRLB_BIN_FACTOR * self.azimuth_resolution_rad).powi(2)
                * self.widen2(cos_azimuth),
            cell2: 0.0,
        }
    }

    /// The azimuth noise terms of a reported point at an azimuth of cosine `cos_azimuth`, by
    /// which the host weights it: [`Self::azimuth_terms`] plus the grid's, and for a part that
    /// merges cells the cell's res²/12 (a power-weighted angle anywhere in its cell; the host
    /// cannot tell merged points from single ones, so every point carries it).
    #[inline]
    fn reported_azimuth_terms(&self, cos_azimuth: f64) -> AzimuthTerms {
        let drawn = self.azimuth_terms(cos_azimuth);
        let widen2 = self.widen2(cos_azimuth);
        AzimuthTerms {
            floor2: drawn.floor2 + self.grid_var_rad2 * widen2,
            cell2: self.merge_var_rad2 * widen2,
            ..drawn
        }
    }
}

impl AzimuthTerms {
    /// Azimuth variance of a single return, rad², at 1/√SNR (linear) `inv_sqrt_snr`.
    #[inline]
    fn var_rad2(&self, inv_sqrt_snr: f64) -> f64 {
        self.floor2 + self.crlb2 * inv_sqrt_snr * inv_sqrt_snr
    }
}

/// AWR1843 parameters: what the part does (its localization's are
/// [`RadarProcessingParams`]; its pose on the vehicle is [`RadarMount`]). `Default`: an
/// indoor short-range chirp profile (3.8 GHz sweep, 256 complex samples, 2 TX × 4 RX
/// TDM-MIMO, 64 chirps per TX) processed as the mmWave SDK demo does.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Awr1843Params {
    /// Rays of the simulated fan (uniform over the field of view). 91 = 1.33° apart, ten per
    /// 15° resolution cell: a 0.25 m plant at 10 m (2.9°) still spans two rays.
    pub rays: usize,
    /// Half field of view in azimuth, ° (datasheet: ±60°).
    pub half_fov_deg: f64,
    /// Maximum range, m: N_samples·c/(2B) = 256 · 3.9 cm ≈ 10 m.
    pub max_range_m: f64,
    /// Range resolution c/(2B), m (3.9 cm at B = 3.8 GHz).
    pub range_resolution_m: f64,
    /// Virtual azimuth antennas N, λ/2 apart: 2 TX × 4 RX TDM-MIMO (AWR1843 datasheet; the
    /// SDK demo's 2-D `channelCfg 15 5`). Their Rayleigh resolution is 2/N in sin φ: 2/8 rad
    /// ≈ 14.3° at boresight, independent beams at sin φ = 0, ±1/4, ±1/2, ±3/4 (0°, ±14.5°,
    /// ±30°, ±48.6°).
    pub virtual_antennas: u32,
    /// Whether the resolution, the angle-FFT grid and the merge cells widen as 1/cos φ off
    /// boresight, as a uniform linear array's beamwidth does (Van Trees, "Optimum Array
    /// Processing", §2.4; Rao, "MIMO Radar", TI SWRA554A, θ_res = 2/(N cos θ)). `false`:
    /// their boresight widths everywhere (uniform in angle).
    pub off_boresight_widening: bool,
    /// Angle-FFT size N_fft: the reported azimuth sits on its grid sin φ = 2k/N_fft (the
    /// SDK's AoA processing zero-pads the N virtual antennas to 64 bins and reports the
    /// peak bin). 0: azimuths off the grid (continuous).
    pub angle_fft_bins: u32,
    /// Whether returns in one range bin and one Doppler bin that lie within one resolution
    /// cell (2/N in sin φ) of each other merge into one point at their power-weighted
    /// sin φ, with their summed power: the angle FFT cannot separate them. `false`: every
    /// ray's return is a point of its own.
    pub merge_cells: bool,
    /// Most points per frame: the demo's output list holds at most
    /// `DPC_OBJDET_MAX_NUM_OBJECTS` = 500 (mmWave SDK 3.x object-detection DPC; 100,
    /// `MMW_MAX_OBJ_OUT`, in SDK 2.x's xwr16xx demo). The strongest are kept.
    pub max_points: usize,
    /// Azimuth error floor (antenna calibration), ° σ.
    pub azimuth_floor_deg: f64,
    /// Doppler resolution λ/(2·N_chirps·N_tx·T_c), m/s (≈0.1 m/s, DESIGN.md).
    pub velocity_resolution_mps: f64,
    /// Unambiguous radial speed N_chirps·Δv/2, m/s; faster returns wrap.
    pub max_velocity_mps: f64,
    /// SNR of a perfect conductor at 1 m at normal incidence, dB (calibrated so concrete at
    /// normal incidence is detected with P_d ≈ 0.5 at 10 m).
    pub snr_1m_db: f64,
    /// Exponent n of the backscatter's cosⁿ(incidence) fall-off (2: Lambertian).
    pub incidence_exponent: i32,
    /// CFAR false-alarm probability per cell.
    pub false_alarm_probability: f64,
    /// Chance that a detected return at grazing incidence on a perfect mirror also shows a
    /// ghost (scaled by the surface's specular reflection coefficient).
    pub multipath_probability: f64,
    /// Mean number of clutter points per frame (Poisson).
    pub clutter_per_frame: f64,
    /// Fix latency after the frame, µs: on-chip processing ≈1.3 ms (SDK demo inter-frame
    /// processing) plus a 64-byte fix over the 921 600 Bd UART (0.7 ms).
    pub latency_us: u64,
}

impl Default for Awr1843Params {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Awr1843Params {
    /// The defaults (see the fields), as a constant for struct updates in constants.
    pub const DEFAULT: Self = Self {
        rays: 91,
        half_fov_deg: 60.0,
        max_range_m: 10.0,
        range_resolution_m: 0.039,
        virtual_antennas: 8,
        off_boresight_widening: true,
        angle_fft_bins: 64,
        merge_cells: true,
        max_points: 500,
        azimuth_floor_deg: 1.0,
        velocity_resolution_mps: 0.1,
        max_velocity_mps: 3.2,
        snr_1m_db: 51.0,
        incidence_exponent: 2,
        false_alarm_probability: 1e-6,
        multipath_probability: 0.1,
        clutter_per_frame: 1.0,
        latency_us: 2_000,
    };

    /// asin(2k/N_fft − 1) for k = 0..=N_fft: the azimuths of the angle-FFT grid, rad, where
    /// every azimuth the part reports lies (empty without the grid or without off-boresight
    /// widening, where the grid is uniform in φ).
    pub(crate) fn grid_azimuths(&self) -> Vec<f64> {
        if !self.off_boresight_widening || self.angle_fft_bins == 0 {
            return Vec::new();
        }
        let bins = f64::from(self.angle_fft_bins);
        (0..=self.angle_fft_bins)
            .map(|k| (2.0 * f64::from(k) / bins - 1.0).asin())
            .collect()
    }

    /// Rayleigh resolution of the virtual array at boresight, 2/N, rad (in sin φ).
    pub fn azimuth_resolution_rad(&self) -> f64 {
        2.0 / f64::from(self.virtual_antennas)
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SensorError> {
        require(
            (2..=4096).contains(&self.rays),
            SENSOR,
            "rays",
            self.rays as f64,
            "2..=4096",
        )?;
        require(
            (2..=256).contains(&self.virtual_antennas),
            SENSOR,
            "virtual_antennas",
            f64::from(self.virtual_antennas),
            "2..=256",
        )?;
        require(
            self.angle_fft_bins == 0
                || (self.virtual_antennas..=4096).contains(&self.angle_fft_bins),
            SENSOR,
            "angle_fft_bins",
            f64::from(self.angle_fft_bins),
            "0 (off) or virtual_antennas..=4096",
        )?;
        require(
            self.max_points >= 1,
            SENSOR,
            "max_points",
            self.max_points as f64,
            "at least 1",
        )?;
        require(
            self.half_fov_deg > 0.0 && self.half_fov_deg < 90.0,
            SENSOR,
            "half_fov_deg",
            self.half_fov_deg,
            "in (0, 90)",
        )?;
        for (field, value) in [
            ("max_range_m", self.max_range_m),
            ("range_resolution_m", self.range_resolution_m),
            ("velocity_resolution_mps", self.velocity_resolution_mps),
            ("max_velocity_mps", self.max_velocity_mps),
        ] {
            positive(SENSOR, field, value)?;
        }
        for (field, value) in [
            ("azimuth_floor_deg", self.azimuth_floor_deg),
            ("clutter_per_frame", self.clutter_per_frame),
        ] {
            non_negative(SENSOR, field, value)?;
        }
        require(
            self.snr_1m_db.is_finite() && self.snr_1m_db <= MAX_SNR_1M_DB,
            SENSOR,
            "snr_1m_db",
            self.snr_1m_db,
            "a finite number, at most 200 dB (a 12-bit ADC and the frame's coherent gain give ~125 dB)",
        )?;
        require(
            self.false_alarm_probability > 0.0 && self.false_alarm_probability < 1.0,
            SENSOR,
            "false_alarm_probability",
            self.false_alarm_probability,
            "in (0, 1)",
        )?;
        latency(SENSOR, "latency_us", self.latency_us)?;
        probability(SENSOR, "multipath_probability", self.multipath_probability)
    }
}

/// The heading and yaw rate the radar's localization takes from the IMU, and how far the
/// heading may be off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuHeading {
    /// The vehicle's heading, rad, counter-clockwise from world +x.
    pub rad: f64,
    /// σ of its error, rad (the fusion core's `Estimator::heading_sigma_rad`): the match
    /// holds the heading fixed, and adds the position error this σ causes (the cloud turns
    /// about the sensor, the lever arm about the reference point) to the fix's covariance.
    pub sigma_rad: f64,
    /// The vehicle's yaw rate, rad/s (the gyro's, less its calibrated bias): with a lever
    /// arm r the radar moves at v + ω × r, and the ego-velocity takes ω × r off.
    pub yaw_rate_radps: f64,
}

impl ImuHeading {
    /// A heading known exactly, not turning.
    pub fn exact(rad: f64) -> Self {
        Self {
            rad,
            sigma_rad: 0.0,
            yaw_rate_radps: 0.0,
        }
    }
}

/// One detected point as the radar reports it (sensor frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarPoint {
    /// Range, m (a multiple of the range resolution).
    pub range_m: f64,
    /// Azimuth, rad, counter-clockwise from boresight.
    pub azimuth_rad: f64,
    /// Radial velocity, m/s (positive: receding), on the Doppler bins, wrapped at ±v_max.
    pub radial_mps: f64,
    /// Detection SNR, linear power ratio (see [`RadarPoint::snr_db`]).
    pub snr: f64,
    /// Ground truth: a multipath ghost or clutter, not a surface (for display and tests;
    /// `false` from a real radar, and never read by [`RadarLocalizer`]).
    pub ghost: bool,
}

impl RadarPoint {
    /// Detection SNR, dB.
    pub fn snr_db(&self) -> f64 {
        10.0 * self.snr.log10()
    }

    /// The point in the world frame for a radar at `position_m` looking along `heading_rad`.
    pub fn world_position(&self, position_m: Point2<f64>, heading_rad: f64) -> Point2<f64> {
        let a = heading_rad + self.azimuth_rad;
        position_m + Vector2::new(a.cos(), a.sin()) * self.range_m
    }
}

/// One frame's point cloud as the radar reports it: what the host receives from a real
/// AWR1843 (SDK demo output) or from [`Awr1843::cloud`].
#[derive(Clone, Debug, PartialEq)]
pub struct RadarCloud {
    /// Measurement time of the frame, µs.
    pub t_us: u64,
    /// Detected points (sensor frame).
    pub points: Vec<RadarPoint>,
}

/// One radar frame: the point cloud and what the radar's localization made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct RadarFrame {
    /// Detected points.
    pub points: Vec<RadarPoint>,
    /// Position (map match) and velocity (Doppler) fix; `None` when the match failed.
    pub fix: Option<RadarFix<f64>>,
    /// Range of the nearest static detection, m (ASA's `d`).
    pub nearest_m: Option<f64>,
    /// Range of the nearest moving detection, m: the nearest Doppler outlier that a second
    /// outlier confirms (within the confirmation distance of `nearest_m`, and with a radial
    /// velocity within the RANSAC band of its own), e.g. a walking person. `None` without
    /// one, and when the ego-velocity fit failed (then no point can be told moving). A
    /// mover whose motion has no radial component (crossing the beam square on, or
    /// standing) looks static and counts in `nearest_m` instead.
    pub nearest_moving_m: Option<f64>,
    /// Full position covariance of the match, m² (the fix carries only its diagonal).
    pub position_cov_m2: Option<Matrix2<f64>>,
    /// Doppler ego-velocity in the world frame, m/s (`None` when the fit failed), also when
    /// the map match failed.
    pub velocity_mps: Option<Vector2<f64>>,
    /// What the map match did (`None` for a frame that did not go through it: a replayed
    /// fix).
    pub match_summary: Option<MatchSummary>,
}

/// Taylor coefficients of sin x / x and of cos x in powers of x², lowest first, to x¹⁶ and
/// x¹⁸.
const SIN_SERIES: [f64; 9] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
const COS_SERIES: [f64; 10] = [
    1.0,
    -0.5,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
    -1.0 / 6_402_373_705_728_000.0,
];

/// The unit vector at angle `a`, rad. Inside ±1.2 rad (the ±60° field of view and its
/// azimuth noise) by the Taylor series of sine and cosine to x¹⁷ and x¹⁸, whose remainders
/// stay below 3e-16 there: a quarter of the cost of libm's `sin_cos`, once per point and
/// frame. Outside, libm.
#[inline]
fn unit_at(a: f64) -> Vector2<f64> {
    if a.abs() > 1.2 {
        let (sin, cos) = a.sin_cos();
        return Vector2::new(cos, sin);
    }
    let x2 = a * a;
    Vector2::new(horner(&COS_SERIES, x2), a * horner(&SIN_SERIES, x2))
}

/// `unit_at(a).y` alone, bit for bit: half the cost.
#[inline]
fn sin_at(a: f64) -> f64 {
    if a.abs() > 1.2 {
        return a.sin();
    }
    a * horner(&SIN_SERIES, a * a)
}

/// The power series with coefficients `series` (lowest first) at `x2`, by Horner's rule.
#[inline]
fn horner(series: &[f64], x2: f64) -> f64 {
    series.iter().rev().fold(0.0, |acc, &c| acc * x2 + c)
}

/// `x.powi(n)` out of line, so the optimizer keeps the product for the usual exponent 2
/// instead of folding both branches back into the library call.
#[cold]
#[inline(never)]
fn powi_cold(x: f64, n: i32) -> f64 {
    x.powi(n)
}

/// The key item of a frame's clutter draws (the rays take 0..rays).
const CLUTTER_ITEM: u64 = u64::MAX;

/// A simulated AWR1843: the point clouds it reports in a world.
#[derive(Clone, Debug)]
pub struct Awr1843 {
    p: Awr1843Params,
    /// Its random stream: each ray's draws keyed by the frame's instant and the ray, the
    /// clutter's by the instant and [`CLUTTER_ITEM`].
    keyed: Keyed,
    /// The draws of the ray (or the clutter) being synthesised.
    rng: Draws,
    map: RadarMap,
    fan: Fan,
    /// Sensor-frame unit direction of every ray.
    ray_dirs: Vec<Vector2<f64>>,
    /// The part's range and azimuth noise.
    model: NoiseModel,
    /// Per ray: [`NoiseModel::azimuth_terms`] at its azimuth.
    azimuth_terms: Vec<AzimuthTerms>,
    /// asin(2k/N_fft − 1) for k = 0..=N_fft: the azimuths of the angle-FFT grid, rad (empty
    /// without the grid or without off-boresight widening).
    grid_azimuths: Vec<f64>,
    /// Linear reflectivity per material (index `Material as usize`).
    reflectivity: [f64; Material::ALL.len()],
    /// |Γ| = √reflectivity per material: the specular coefficient at normal incidence.
    gamma: [f64; Material::ALL.len()],
    snr_1m: f64,
    ln_pfa: f64,
    // Per-frame scratch.
    /// The fan cast from the true pose (the returns).
    returns: FanCast,
    /// Per ray, the nearest mover's hit short of the static return and its velocity, m/s
    /// (empty without movers).
    mover_hits: Vec<Option<(FanHit, Vector2<f64>)>>,
    /// Per point of the frame so far, its resolution cell (see [`FrameCells`]).
    cells: FrameCells,
}

/// What a point's resolution cell has gathered: its summed power and power-weighted angle
/// coordinate (sin φ, or φ without off-boresight widening).
#[derive(Clone, Copy, Debug)]
struct Cell {
    /// Summed linear SNR of the returns merged into the point.
    power: f64,
    /// Power-weighted angle coordinate.
    u: f64,
    /// Whether more than one return merged (the azimuth is then `u`'s).
    merged: bool,
    /// Its slot in [`FrameCells::heads`].
    slot: u32,
    /// 1 + the index of the next older cell of the same slot; 0: none.
    older: u32,
}

/// How near two returns must be to merge: within one resolution cell `cell` of angle
/// coordinate, and in one range bin and one Doppler bin (half a bin `half_dr`, m, and
/// `half_dv`, m/s, apart at most: both sit on the bins).
#[derive(Clone, Copy, Debug)]
struct MergeLimits {
    cell: f64,
    half_dr: f64,
    half_dv: f64,
}

/// Most range-bin slots of [`FrameCells::heads`]: farther bins share the last (an engineering
/// bound on the scratch; 4096 bins are 160 m at the default 3.9 cm).
const MAX_RANGE_SLOTS: usize = 4096;

/// The frame's points' resolution cells, one per point in the points' order, chained by range
/// bin so that a return finds the points of its bin without a scan over the frame.
#[derive(Clone, Debug)]
struct FrameCells {
    cells: Vec<Cell>,
    /// Per range bin (the farthest share the last slot), 1 + the index of its newest cell;
    /// 0: none.
    heads: Vec<u32>,
    /// 1 / range resolution, 1/m.
    bins_per_m: f64,
}

impl FrameCells {
    /// Room for `points` cells, ranges to `max_range_m` on bins of `range_resolution_m`.
    fn new(points: usize, max_range_m: f64, range_resolution_m: f64) -> Self {
        // Two bins of slack for range noise past the maximum range.
        let bins = (max_range_m / range_resolution_m + 2.0).min(MAX_RANGE_SLOTS as f64);
        Self {
            cells: Vec::with_capacity(points),
            heads: vec![0; bins as usize + 1],
            bins_per_m: 1.0 / range_resolution_m,
        }
    }

    /// Forgets the frame.
    fn clear(&mut self) {
        for c in &self.cells {
            self.heads[c.slot as usize] = 0;
        }
        self.cells.clear();
    }

    /// The slot of range `range_m` (positive, on the bins: its bin index, exactly).
    #[inline]
    fn slot(&self, range_m: f64) -> usize {
        // Through u32: a cheaper saturating conversion than to usize.
        ((range_m * self.bins_per_m + 0.5) as u32 as usize).min(self.heads.len() - 1)
    }

    /// Adds `point`, at angle coordinate `u`, to the frame's `points`: merged (with `merge`)
    /// into the newest earlier point within its limits, else a point of its own. The rays
    /// come in azimuth order, so the search ends at the first point, newest first, that is
    /// a cell or more back in angle (one whose azimuth noise put it out of order can hide an
    /// earlier point of the cell: a merge missed, rarely). A point within the limits is in
    /// the return's range bin, so only that bin's chain is searched for it; then the points
    /// after it are checked for one a cell back, which would have ended the search first.
    fn add(
        &mut self,
        points: &mut Vec<RadarPoint>,
        point: RadarPoint,
        u: f64,
        merge: Option<MergeLimits>,
    ) {
        let slot = self.slot(point.range_m);
        if let Some(m) = merge
            && let Some(i) = self.merge_target(points, &point, u, slot, m)
        {
            let (q, c) = (&mut points[i], &mut self.cells[i]);
            c.power += point.snr;
            c.u += point.snr / c.power * (u - c.u);
            c.merged = true;
            q.snr = c.power;
            q.ghost &= point.ghost;
            return;
        }
        points.push(point);
        self.cells.push(Cell {
            power: point.snr,
            u,
            merged: false,
            slot: slot as u32,
            older: self.heads[slot],
        });
        self.heads[slot] = self.cells.len() as u32;
    }

    /// The index of the point `point` (at angle coordinate `u`, range slot `slot`) merges
    /// into, if any (see [`FrameCells::add`]).
    #[inline]
    fn merge_target(
        &self,
        points: &[RadarPoint],
        point: &RadarPoint,
        u: f64,
        slot: usize,
        m: MergeLimits,
    ) -> Option<usize> {
        let ends_search = |c: &Cell| u - c.u >= m.cell;
        let mut link = self.heads[slot];
        while link != 0 {
            let i = link as usize - 1;
            let c = &self.cells[i];
            if ends_search(c) {
                return None;
            }
            let q = &points[i];
            if (q.range_m - point.range_m).abs() < m.half_dr
                && u - c.u > -m.cell
                && (q.radial_mps - point.radial_mps).abs() < m.half_dv
            {
                return (!self.cells[i + 1..].iter().any(ends_search)).then_some(i);
            }
            link = c.older;
        }
        None
    }
}

impl Awr1843 {
    /// A radar seeing `world`; noise from the stream `"radar"` of `seed`. It keeps only the
    /// world's flattened map.
    pub fn new(p: Awr1843Params, world: &Scene, seed: u64) -> Result<Self, SensorError> {
        p.validate()?;
        let fan = Fan::new(p.half_fov_deg.to_radians(), p.rays);
        let ray_dirs = fan.directions();
        let model = NoiseModel::new(&p);
        let azimuth_terms = ray_dirs.iter().map(|d| model.azimuth_terms(d.x)).collect();
        let grid_azimuths = p.grid_azimuths();
        let reflectivity =
            Material::ALL.map(|m| 10f64.powf(m.props().radar_reflectivity_db / 10.0));
        let keyed = Keyed::new(seed, "radar");
        Ok(Self {
            rng: keyed.draws(0, 0),
            keyed,
            map: RadarMap::new(world),
            fan,
            ray_dirs,
            model,
            azimuth_terms,
            grid_azimuths,
            reflectivity,
            gamma: reflectivity.map(f64::sqrt),
            snr_1m: 10f64.powf(p.snr_1m_db / 10.0),
            ln_pfa: p.false_alarm_probability.ln(),
            returns: FanCast::new(p.rays),
            mover_hits: Vec::with_capacity(p.rays),
            cells: FrameCells::new(p.rays + 16, p.max_range_m, p.range_resolution_m),
            p,
        })
    }

    /// Linear SNR of a surface of `material` at `range_m` seen at `cos_incidence`.
    #[inline]
    fn snr(&self, material: Material, range_m: f64, cos_incidence: f64) -> f64 {
        // The default exponent 2 as a product (`powi` with a run-time exponent is a call).
        let fall_off = if self.p.incidence_exponent == 2 {
            cos_incidence * cos_incidence
        } else {
            powi_cold(cos_incidence, self.p.incidence_exponent)
        };
        self.snr_1m * self.reflectivity[material as usize] * fall_off
            / (range_m * range_m * range_m)
    }

    /// One Swerling-I CFAR decision at linear SNR `snr`: the cell's power (signal plus
    /// noise, exponentially distributed with mean 1 + SNR in noise units) exceeds the
    /// threshold −ln P_fa; so `P_d = P_fa^(1/(1+SNR))`.
    #[inline]
    fn detect(&mut self, snr: f64) -> bool {
        let power: f64 = self.rng.sample(Exp1);
        power * (1.0 + snr) > -self.ln_pfa
    }

    /// Value on bins of width `bin`.
    #[inline]
    fn on_bins(v: f64, bin: f64) -> f64 {
        crate::round(v / bin) * bin
    }

    /// Doppler as reported: noise, Doppler bins, wrap into [−v_max, v_max); `inv_sqrt_snr` is
    /// the square root of the linear SNR.
    #[inline]
    fn doppler(&mut self, radial_mps: f64, inv_sqrt_snr: f64) -> f64 {
        let dv = self.p.velocity_resolution_mps;
        let n: f64 = self.rng.sample(StandardNormal);
        let v = Self::on_bins(radial_mps + CRLB_BIN_FACTOR * dv * inv_sqrt_snr * n, dv);
        let v_max = self.p.max_velocity_mps;
        if (-v_max..v_max).contains(&v) {
            v // the usual case: no wrap, and no float-to-integer round trip
        } else {
            let span = 2.0 * v_max;
            v - span * floor((v + v_max) / span)
        }
    }

    /// Range and azimuth as reported for a return at `range_m` on ray `ray`; `inv_sqrt_snr`
    /// is 1/√SNR (linear).
    #[inline]
    fn measure(&mut self, range_m: f64, ray: usize, inv_sqrt_snr: f64) -> (f64, f64) {
        let dr = self.p.range_resolution_m;
        let azimuth_rad = self.fan.azimuth(ray);
        let sigma_r = self.model.range_sigma_m(inv_sqrt_snr);
        let sigma_a2 = self.azimuth_terms[ray].var_rad2(inv_sqrt_snr);
        let (n_r, n_a): (f64, f64) = (
            self.rng.sample(StandardNormal),
            self.rng.sample(StandardNormal),
        );
        let range = Self::on_bins(range_m + sigma_r * n_r, dr).max(dr);
        (range, azimuth_rad + sigma_a2.sqrt() * n_a)
    }

    /// The point cloud the radar reports at the true state `truth`, stamped `truth.t_us`,
    /// in the static world: [`Awr1843::cloud_among`] without movers.
    pub fn cloud(&mut self, truth: &GroundTruth) -> RadarCloud {
        self.cloud_among(truth, &[])
    }

    /// The point cloud at `truth` with `movers` (as they are at `truth.t_us`) in the world.
    ///
    /// Per ray, a mover nearer than the static surface replaces it (and one behind it is
    /// not seen); its return has the SNR of its material and incidence and the relative
    /// radial velocity `(v_mover − v_radar)·dir` (positive: receding), with the same draws
    /// keyed by the instant and the ray as a static return, so a ray that meets no mover
    /// reports exactly what it reports without movers. Movers make no ghosts and do not
    /// block the bounce of a static return's ghost.
    pub fn cloud_among(&mut self, truth: &GroundTruth, movers: &[Moving]) -> RadarCloud {
        let origin = truth.position_m;
        self.returns.cast(
            &self.map,
            &self.fan,
            &self.ray_dirs,
            origin,
            truth.heading_rad,
            self.p.max_range_m,
        );
        self.cast_movers(origin, truth.heading_rad, movers);
        let v_sensor = self.returns.rot.inverse() * truth.velocity_mps;
        // Room for a return per ray and a few ghosts and false alarms: no reallocation.
        let mut points: Vec<RadarPoint> = Vec::with_capacity(self.p.rays + 16);
        self.cells.clear();
        let instant = self.keyed.at(truth.t_us);
        for j in 0..self.p.rays {
            let mut hit = self.returns.hits[j];
            let d = self.returns.dirs[j];
            // The nearest mover short of the static surface, if any: its velocity.
            let mut mover_velocity: Option<Vector2<f64>> = None;
            if let Some((h, v)) = self.mover_hits.get(j).copied().flatten() {
                hit = h;
                mover_velocity = Some(v);
            }
            if hit.distance_m.is_infinite() {
                continue;
            }
            // This ray's detection, noise and ghost at this instant, whatever the frame rate.
            self.rng = instant.draws(j as u64);
            let cos_inc = hit.normal.dot(&d).abs();
            let snr = self.snr(hit.material, hit.distance_m, cos_inc);
            if !self.detect(snr) {
                continue;
            }
            // Static: −v_radar·dir (sensor frame); a mover adds its own v·dir (world frame).
            let radial = match mover_velocity {
                None => -v_sensor.dot(&self.ray_dirs[j]),
                Some(v) => v.dot(&d) - v_sensor.dot(&self.ray_dirs[j]),
            };
            let inv_sqrt_snr = 1.0 / snr.sqrt();
            let (range, azimuth) = self.measure(hit.distance_m, j, inv_sqrt_snr);
            let radial_mps = self.doppler(radial, inv_sqrt_snr);
            self.add_return(
                &mut points,
                RadarPoint {
                    range_m: range,
                    azimuth_rad: azimuth,
                    radial_mps,
                    snr,
                    ghost: false,
                },
            );
            if mover_velocity.is_none() {
                self.ghost(origin, d, hit, cos_inc, j, radial, &mut points);
            }
        }
        self.rng = instant.draws(CLUTTER_ITEM);
        self.clutter(&mut points);
        self.report(&mut points);
        RadarCloud {
            t_us: truth.t_us,
            points,
        }
    }

    /// The angle coordinate of the resolution cells at azimuth `azimuth_rad`: sin φ, or φ
    /// without off-boresight widening.
    #[inline]
    fn angle_coordinate(&self, azimuth_rad: f64) -> f64 {
        if self.p.off_boresight_widening {
            sin_at(azimuth_rad)
        } else {
            azimuth_rad
        }
    }

    /// Adds a return (direct or ghost) to the frame's points: merged into an earlier point in
    /// its range bin and Doppler bin whose angle coordinate is within one resolution cell
    /// (with `merge_cells`), else a point of its own (see [`FrameCells::add`]).
    fn add_return(&mut self, points: &mut Vec<RadarPoint>, point: RadarPoint) {
        let u = self.angle_coordinate(point.azimuth_rad);
        let merge = self.p.merge_cells.then_some(MergeLimits {
            cell: self.model.azimuth_resolution_rad,
            half_dr: 0.5 * self.p.range_resolution_m,
            half_dv: 0.5 * self.p.velocity_resolution_mps,
        });
        self.cells.add(points, point, u, merge);
    }

    /// The frame as the part reports it: merged points at their cells' power-weighted
    /// angle, every azimuth on the angle-FFT grid (with one), then the `max_points`
    /// strongest.
    fn report(&mut self, points: &mut Vec<RadarPoint>) {
        let bins = f64::from(self.p.angle_fft_bins);
        for (i, q) in points.iter_mut().enumerate() {
            // Clutter comes after the returns, without a cell.
            let (u, merged) = self
                .cells
                .cells
                .get(i)
                .map_or((None, false), |c| (Some(c.u), c.merged));
            let widening = self.p.off_boresight_widening;
            if bins == 0.0 {
                if merged {
                    q.azimuth_rad =
                        u.map_or(q.azimuth_rad, |u| if widening { u.asin() } else { u });
                }
                continue;
            }
            let u = u.unwrap_or_else(|| self.angle_coordinate(q.azimuth_rad));
            q.azimuth_rad = if widening {
                let k = crate::round((u.clamp(-1.0, 1.0) + 1.0) * 0.5 * bins);
                self.grid_azimuths[k as u32 as usize]
            } else {
                let g = 2.0 / bins;
                crate::round(u / g) * g
            };
        }
        if points.len() > self.p.max_points {
            points.sort_unstable_by(|a, b| b.snr.total_cmp(&a.snr));
            points.truncate(self.p.max_points);
        }
    }

    /// Per ray, the nearest mover short of the static return (and within range) and its
    /// velocity, into `mover_hits`; empty without movers. Each mover is tested only on the
    /// rays its bounding circle subtends.
    fn cast_movers(&mut self, origin: Point2<f64>, heading_rad: f64, movers: &[Moving]) {
        self.mover_hits.clear();
        if movers.is_empty() {
            return;
        }
        self.mover_hits.resize(self.p.rays, None);
        for m in movers {
            let (centre, radius_m) = m.bounding_circle();
            let rc = centre - origin;
            let dist = rc.norm();
            if dist - radius_m > self.p.max_range_m {
                continue;
            }
            let rays = if dist <= radius_m {
                0..self.p.rays
            } else {
                self.fan.rays_about(rc, dist, radius_m, heading_rad)
            };
            for j in rays {
                let limit = match self.mover_hits[j] {
                    Some((h, _)) => h.distance_m,
                    None => self.returns.hits[j].distance_m.min(self.p.max_range_m),
                };
                let mut nearest = NearestHit::new(origin, self.returns.dirs[j], limit);
                if m.offer(&mut nearest)
                    && let Some(h) = nearest.best
                {
                    let hit = FanHit {
                        distance_m: h.distance_m,
                        normal: h.normal,
                        material: h.material,
                        surface: u32::MAX,
                    };
                    self.mover_hits[j] = Some((hit, m.velocity_mps));
                }
            }
        }
    }

    /// A multipath ghost of the return `hit` along `d`: the specular bounce off the surface
    /// reaches a second surface and comes back the same way, so the radar sees it along the
    /// first ray at the total path length, beyond the surface; its Doppler is that of the
    /// static mirror image, the same as the direct return's.
    #[allow(clippy::too_many_arguments)]
    fn ghost(
        &mut self,
        origin: Point2<f64>,
        d: Vector2<f64>,
        hit: FanHit,
        cos_inc: f64,
        ray: usize,
        radial: f64,
        points: &mut Vec<RadarPoint>,
    ) {
        // Specular coefficient from |Γ| at normal incidence to 1 at grazing.
        let gamma = self.gamma[hit.material as usize];
        let specular = gamma + (1.0 - gamma) * (1.0 - cos_inc);
        let u: f64 = self.rng.random();
        if u >= self.p.multipath_probability * specular {
            return;
        }
        let bounce = d - hit.normal * (2.0 * d.dot(&hit.normal));
        let at = origin + d * hit.distance_m + hit.normal * 1e-6;
        let Some(second) = self
            .map
            .ray_cast(at, bounce, self.p.max_range_m - hit.distance_m)
        else {
            return;
        };
        let total = hit.distance_m + second.distance_m;
        // Two specular reflections off the first surface, out and back: |Γ|² in power each.
        let one_bounce = specular * specular;
        let snr = one_bounce
            * one_bounce
            * self.snr(second.material, total, second.normal.dot(&bounce).abs());
        if !self.detect(snr) {
            return;
        }
        // The radar cannot tell a ghost from a surface: same noise model as a direct return.
        let inv_sqrt_snr = 1.0 / snr.sqrt();
        let (range, azimuth) = self.measure(total, ray, inv_sqrt_snr);
        let radial_mps = self.doppler(radial, inv_sqrt_snr);
        self.add_return(
            points,
            RadarPoint {
                range_m: range,
                azimuth_rad: azimuth,
                radial_mps,
                snr,
                ghost: true,
            },
        );
    }

    /// Sparse clutter: a Poisson number of false alarms, uniform in range, azimuth and
    /// Doppler, just above the detection threshold.
    fn clutter(&mut self, points: &mut Vec<RadarPoint>) {
        let limit = (-self.p.clutter_per_frame).exp();
        let mut product: f64 = self.rng.random();
        let threshold_snr = self.ln_pfa / 0.5f64.ln() - 1.0; // P_d = 0.5
        while product > limit {
            let (a, r, v, e): (f64, f64, f64, f64) = (
                self.rng.random(),
                self.rng.random(),
                self.rng.random(),
                self.rng.sample(Exp1),
            );
            let dr = self.p.range_resolution_m;
            points.push(RadarPoint {
                range_m: Self::on_bins(dr + r * (self.p.max_range_m - dr), dr),
                azimuth_rad: (2.0 * a - 1.0) * self.fan.half_fov_rad,
                radial_mps: Self::on_bins(
                    (2.0 * v - 1.0) * self.p.max_velocity_mps,
                    self.p.velocity_resolution_mps,
                ),
                // 3 dB per unit of an exponential above the threshold.
                snr: threshold_snr * 10f64.powf(0.3 * e),
                ghost: true,
            });
            let next: f64 = self.rng.random();
            product *= next;
        }
    }
}

#[cfg(test)]
mod tests;
