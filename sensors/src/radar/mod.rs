//! TI AWR1843 77–81 GHz FMCW radar (AWR1843 datasheet SWRS222; mmWave SDK demo output
//! format) and the radar's own localization: Doppler ego-velocity and map matching.
//!
//! Point cloud: a fan of rays over the field of view is intersected with the map; each first
//! hit is detected with the probability a CFAR detector has at its SNR (Swerling I:
//! `P_d = P_fa^(1/(1+SNR))`, Richards, "Fundamentals of Radar Signal Processing" §6.3), the
//! SNR from the radar equation for an extended surface (`∝ reflectivity · cosⁿθ / R³`);
//! range and Doppler are reported on their FFT bins as the SDK demo does, with Cramér–Rao
//! noise `0.551·bin/√SNR` (single-tone frequency estimation); azimuth noise from the angular
//! resolution and SNR plus a calibration floor; returns from neighbouring rays in one range
//! bin merge into one point; specular double bounces give ghosts beyond walls; sparse
//! clutter. Localization: see [`Awr1843::frame`].

mod map;

use feel_fusion::RadarFix;
use nalgebra::{Matrix2, Point2, Rotation2, Vector2};
use rand::RngExt;
use rand_distr::{Exp1, StandardNormal};

use crate::error::{SensorError, non_negative, positive, probability, require};
use crate::geometry::{Material, Scene};
use crate::rng::{SensorRng, stream};
use crate::truth::GroundTruth;
use map::{Fan, FanCast, FanHit, RadarMap, floor};

const SENSOR: &str = "awr1843";

/// Distance within which a second return must confirm the nearest one before it counts as an
/// obstacle for ASA, m (five range bins).
const NEAREST_CONFIRM_M: f64 = 0.2;

/// Cramér–Rao factor of single-tone frequency estimation in FFT bins: √12/(2π) per
/// √(post-FFT SNR) (Kay, "Fundamentals of Statistical Signal Processing I", §3.11).
const CRLB_BIN_FACTOR: f64 = 0.551;

/// AWR1843 parameters. `Default`: an indoor short-range chirp profile (3.8 GHz sweep, 256
/// complex samples, 2 TX × 4 RX TDM-MIMO, 64 chirps per TX) and the radar's localization.
#[derive(Clone, Copy, Debug, PartialEq)]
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
    /// Azimuth resolution at boresight, ° (8 virtual antennas: ≈ 2/8 rad ≈ 15°).
    pub azimuth_resolution_deg: f64,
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
    /// Most RANSAC draws for the ego-velocity (it stops early once 90 % of the points agree).
    pub ransac_iterations: usize,
    /// RANSAC inlier band on the radial velocity, m/s.
    pub ransac_threshold_mps: f64,
    /// Fewest Doppler inliers for an ego-velocity. Three fit the two unknowns with one check
    /// to spare, and in a sparse frame (a wall close ahead merges into two or three points,
    /// the rest ghosts and clutter) three chance agreements gave a confident velocity 1 m/s
    /// off; four leave two checks.
    pub min_doppler_inliers: usize,
    /// ICP iterations of the map match.
    pub icp_iterations: usize,
    /// ICP gate on a point's distance from its surface in the first iteration, m (halved
    /// from the second on): farther points are ghosts or objects the map lacks.
    pub icp_gate_m: f64,
    /// Widest first-iteration gate, m: after each frame without a fix the gate doubles, up
    /// to this, so a match that lost track can find the map again.
    pub recovery_gate_m: f64,
    /// σ of the prior position (previous fix propagated with the radar's velocity), m: the
    /// match returns the prior with this σ along directions the map does not constrain.
    pub prior_sigma_m: f64,
    /// Map and model error added to every point's σ, m.
    pub map_sigma_m: f64,
    /// Fewest matched points for a position fix.
    pub min_match_points: usize,
    /// Smallest share of the points offered to the match that it must pair for a fix. In
    /// the cluttered office a match on track pairs 45–65 % of them (corners, ghosts and
    /// false alarms make the rest); one that pairs a few has slid off the map, and its fix
    /// would seed the next frame's prior (e2-race-low: 4 of 51 paired 0.9 m off, and the
    /// next frames locked 2.8 m off with σ 0.1 m).
    pub min_match_fraction: f64,
    /// Velocity variance when the Doppler fit fails, (m/s)².
    pub unknown_velocity_var_m2ps2: f64,
    /// Fix latency after the frame, µs: on-chip processing ≈1.3 ms (SDK demo inter-frame
    /// processing) plus a 64-byte fix over the 921 600 Bd UART (0.7 ms).
    pub latency_us: u64,
}

impl Default for Awr1843Params {
    fn default() -> Self {
        Self {
            rays: 91,
            half_fov_deg: 60.0,
            max_range_m: 10.0,
            range_resolution_m: 0.039,
            azimuth_resolution_deg: 15.0,
            azimuth_floor_deg: 1.0,
            velocity_resolution_mps: 0.1,
            max_velocity_mps: 3.2,
            snr_1m_db: 51.0,
            incidence_exponent: 2,
            false_alarm_probability: 1e-6,
            multipath_probability: 0.1,
            clutter_per_frame: 1.0,
            ransac_iterations: 16,
            ransac_threshold_mps: 0.12,
            min_doppler_inliers: 4,
            icp_iterations: 6,
            icp_gate_m: 0.5,
            recovery_gate_m: 2.0,
            prior_sigma_m: 1.0,
            map_sigma_m: 0.02,
            min_match_points: 4,
            min_match_fraction: 0.3,
            unknown_velocity_var_m2ps2: 100.0,
            latency_us: 2_000,
        }
    }
}

impl Awr1843Params {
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
            self.half_fov_deg > 0.0 && self.half_fov_deg < 90.0,
            SENSOR,
            "half_fov_deg",
            self.half_fov_deg,
            "in (0, 90)",
        )?;
        for (field, value) in [
            ("max_range_m", self.max_range_m),
            ("range_resolution_m", self.range_resolution_m),
            ("azimuth_resolution_deg", self.azimuth_resolution_deg),
            ("velocity_resolution_mps", self.velocity_resolution_mps),
            ("max_velocity_mps", self.max_velocity_mps),
            ("ransac_threshold_mps", self.ransac_threshold_mps),
            ("icp_gate_m", self.icp_gate_m),
            ("recovery_gate_m", self.recovery_gate_m),
            ("prior_sigma_m", self.prior_sigma_m),
            ("map_sigma_m", self.map_sigma_m),
            (
                "unknown_velocity_var_m2ps2",
                self.unknown_velocity_var_m2ps2,
            ),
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
            self.snr_1m_db.is_finite(),
            SENSOR,
            "snr_1m_db",
            self.snr_1m_db,
            "a finite number",
        )?;
        require(
            self.false_alarm_probability > 0.0 && self.false_alarm_probability < 1.0,
            SENSOR,
            "false_alarm_probability",
            self.false_alarm_probability,
            "in (0, 1)",
        )?;
        probability(SENSOR, "multipath_probability", self.multipath_probability)?;
        probability(SENSOR, "min_match_fraction", self.min_match_fraction)?;
        require(
            self.min_match_points >= 2,
            SENSOR,
            "min_match_points",
            self.min_match_points as f64,
            "at least 2",
        )?;
        require(
            self.min_doppler_inliers >= 3,
            SENSOR,
            "min_doppler_inliers",
            self.min_doppler_inliers as f64,
            "at least 3",
        )?;
        require(
            self.icp_iterations >= 1,
            SENSOR,
            "icp_iterations",
            self.icp_iterations as f64,
            "at least 1",
        )?;
        require(
            self.ransac_iterations >= 1,
            SENSOR,
            "ransac_iterations",
            self.ransac_iterations as f64,
            "at least 1",
        )
    }
}

/// The heading the radar's localization takes from the IMU, and how far it may be off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuHeading {
    /// Heading, rad, counter-clockwise from world +x.
    pub rad: f64,
    /// σ of its error, rad (the fusion core's `Estimator::heading_sigma_rad`): the match
    /// holds the heading fixed, and adds the position error this σ causes (the cloud turns
    /// about the sensor) to the fix's covariance.
    pub sigma_rad: f64,
}

impl ImuHeading {
    /// A heading known exactly.
    pub fn exact(rad: f64) -> Self {
        Self {
            rad,
            sigma_rad: 0.0,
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
    /// Ground truth: a multipath ghost or clutter, not a surface (for display and tests).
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

/// One radar frame: the point cloud and what the radar's localization made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct RadarFrame {
    /// Detected points.
    pub points: Vec<RadarPoint>,
    /// Position (map match) and velocity (Doppler) fix; `None` when the match failed.
    pub fix: Option<RadarFix<f64>>,
    /// Range of the nearest static detection, m (ASA's `d`).
    pub nearest_m: Option<f64>,
    /// Full position covariance of the match, m² (the fix carries only its diagonal).
    pub position_cov_m2: Option<Matrix2<f64>>,
    /// Doppler ego-velocity in the world frame, m/s (`None` when the fit failed), also when
    /// the map match failed.
    pub velocity_mps: Option<Vector2<f64>>,
}

/// Per-point noise of a detection, for the map match's weights.
#[derive(Clone, Copy, Debug)]
struct PointNoise {
    range_var_m2: f64,
    azimuth_var_rad2: f64,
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
    let horner = |series: &[f64]| series.iter().rev().fold(0.0, |acc, &c| acc * x2 + c);
    Vector2::new(horner(&COS_SERIES), a * horner(&SIN_SERIES))
}

/// `x.powi(n)` out of line, so the optimizer keeps the product for the usual exponent 2
/// instead of folding both branches back into the library call.
#[cold]
#[inline(never)]
fn powi_cold(x: f64, n: i32) -> f64 {
    x.powi(n)
}

/// A map surface as the match sees it along one ray: a point on it, m, its unit normal, and
/// how far the same surface goes on either side.
#[derive(Clone, Copy, Debug)]
struct SurfaceLine {
    point: Vector2<f64>,
    normal: Vector2<f64>,
    /// Whether this ray and both neighbours meet this one surface (the fan's own edge does
    /// not count): no pairing without.
    interior: bool,
    /// Rays on each side (the fewer of the two) to a corner, where the surface meets another
    /// at nearly the same depth (an occlusion edge, where the depth jumps by a gate or more,
    /// does not count: the gate refuses points paired across it).
    corner_clearance: u16,
    /// Whether the surface curves here (a disc: the neighbours' normals differ).
    curved: bool,
}

/// How many σ of a point's azimuth noise the surface under its ray must extend on both sides
/// before the match pairs it (see [`SurfaceCache::pair`]).
const PAIRING_SIGMAS: f64 = 2.0;

/// The fan cast from `origin` at `heading_rad` for the match's association, one
/// [`SurfaceLine`] per ray. It is reused while the estimate stays within
/// [`SurfaceCache::REUSE_M`] and [`SurfaceCache::REUSE_RAD`] of where it was cast: a point is
/// then paired through its bearing from `origin`, so only occlusion edges move, by millimetres.
#[derive(Clone, Debug)]
struct SurfaceCache {
    origin: Vector2<f64>,
    heading_rad: f64,
    /// Whether the lines were ever cast.
    valid: bool,
    /// Largest depth step between two surfaces that still makes a corner, m (the match's
    /// first gate).
    corner_depth_m: f64,
    cast: FanCast,
    lines: Vec<SurfaceLine>,
}

impl SurfaceCache {
    /// Largest move of the estimate before the fan is recast, m.
    const REUSE_M: f64 = 0.05;
    /// Largest turn before the fan is recast, rad (2°: the fan's edges still cover the view).
    const REUSE_RAD: f64 = 0.035;

    fn new(rays: usize, corner_depth_m: f64) -> Self {
        Self {
            corner_depth_m,
            origin: Vector2::zeros(),
            heading_rad: 0.0,
            valid: false,
            cast: FanCast::new(rays),
            lines: vec![
                SurfaceLine {
                    point: Vector2::zeros(),
                    normal: Vector2::zeros(),
                    interior: false,
                    corner_clearance: 0,
                    curved: false,
                };
                rays
            ],
        }
    }

    /// Whether the cached cast still serves an estimate at `x`, `heading_rad`.
    fn covers(&self, x: Vector2<f64>, heading_rad: f64) -> bool {
        self.valid
            && (x - self.origin).norm_squared() < Self::REUSE_M * Self::REUSE_M
            && map::wrap_angle(heading_rad - self.heading_rad).abs() < Self::REUSE_RAD
    }

    /// Casts the fan of `ray_dirs` (sensor frame) from `x` at `heading_rad`.
    fn cast(
        &mut self,
        map: &RadarMap,
        fan: &Fan,
        ray_dirs: &[Vector2<f64>],
        max_range_m: f64,
        x: Vector2<f64>,
        heading_rad: f64,
    ) {
        self.cast.cast(
            map,
            fan,
            ray_dirs,
            Point2::from(x),
            heading_rad,
            max_range_m,
        );
        let hits = &self.cast.hits;
        let last = hits.len() - 1;
        for (j, (line, (hit, d))) in self
            .lines
            .iter_mut()
            .zip(hits.iter().zip(&self.cast.dirs))
            .enumerate()
        {
            let neighbours = [&hits[j.saturating_sub(1)], &hits[(j + 1).min(last)]];
            *line = SurfaceLine {
                point: x + d * hit.distance_m.min(max_range_m),
                normal: hit.normal,
                interior: hit.surface != u32::MAX
                    && neighbours.iter().all(|n| n.surface == hit.surface),
                corner_clearance: 0,
                curved: neighbours.iter().any(|n| n.normal != hit.normal),
            };
        }
        // Rays to the nearest corner, counted from the left, then capped from the right.
        let corner_depth_m = self.corner_depth_m;
        let step = |run: u16, j: usize, k: usize| {
            let (a, b) = (&hits[j], &hits[k]);
            if a.surface == b.surface {
                run.saturating_add(1)
            } else if (a.distance_m - b.distance_m).abs() < corner_depth_m {
                0 // a corner
            } else {
                u16::MAX // an occlusion edge, or a ray that meets nothing (infinite distance)
            }
        };
        let mut run = u16::MAX; // the fan's edge is no corner
        for j in 1..=last {
            run = step(run, j, j - 1);
            self.lines[j].corner_clearance = run;
        }
        self.lines[0].corner_clearance = u16::MAX;
        let mut run = u16::MAX;
        for j in (0..last).rev() {
            run = step(run, j, j + 1);
            self.lines[j].corner_clearance = self.lines[j].corner_clearance.min(run);
        }
        (self.origin, self.heading_rad, self.valid) = (x, heading_rad, true);
    }

    /// The line point `world`, whose azimuth σ is `azimuth_sigma_rad`, is paired with, as
    /// (normal, signed distance m): that of the ray through it (seen from `origin`), or on
    /// a disc the nearest of that ray's and its neighbours' tangent lines. `None`: outside
    /// the fan, nothing there, a ray beside an edge, or one within [`PAIRING_SIGMAS`] σ of a
    /// corner. There the point could lie on either surface, and pairing it with the one the
    /// estimate favours only reinforces the estimate's error: with one ray of margin, end-wall
    /// points a few σ of azimuth noise from a corner were paired with the side wall as the
    /// side walls left the fan, and gave fixes 0.3 m off across the room with σ 0.06 m.
    fn pair(
        &self,
        fan: &Fan,
        world: Vector2<f64>,
        azimuth_sigma_rad: f64,
    ) -> Option<(Vector2<f64>, f64)> {
        // In the cast's sensor frame, where the bearing needs no wrapping.
        let rel = self
            .cast
            .rot
            .inverse_transform_vector(&(world - self.origin));
        let bearing = map::fast_atan2(rel.y, rel.x);
        // The nearest ray (rounded by truncation of a non-negative value).
        let index = fan.index(bearing) + 0.5;
        if !(0.0..fan.rays as f64).contains(&index) {
            return None;
        }
        let j = index as usize;
        let line = &self.lines[j];
        if !line.interior
            || f64::from(line.corner_clearance)
                < PAIRING_SIGMAS * azimuth_sigma_rad * fan.rays_per_rad
        {
            return None;
        }
        let distance = |l: &SurfaceLine| (l.normal, l.normal.dot(&(world - l.point)));
        if line.curved {
            self.lines[j.saturating_sub(1)..=(j + 1).min(fan.rays - 1)]
                .iter()
                .map(distance)
                .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        } else {
            Some(distance(line))
        }
    }
}

/// A simulated AWR1843 with its own localization.
#[derive(Clone, Debug)]
pub struct Awr1843 {
    p: Awr1843Params,
    rng: SensorRng,
    map: RadarMap,
    fan: Fan,
    /// Sensor-frame unit direction of every ray.
    ray_dirs: Vec<Vector2<f64>>,
    /// Per ray: (0.551 · azimuth resolution there)², rad² (the resolution widens as 1/cos φ
    /// off boresight).
    azimuth_crlb2: Vec<f64>,
    /// Azimuth calibration floor², rad².
    azimuth_floor2: f64,
    /// Linear reflectivity per material (index `Material as usize`).
    reflectivity: [f64; Material::ALL.len()],
    /// |Γ| = √reflectivity per material: the specular coefficient at normal incidence.
    gamma: [f64; Material::ALL.len()],
    snr_1m: f64,
    ln_pfa: f64,
    // Per-frame scratch.
    /// The fan cast from the true pose (the returns).
    returns: FanCast,
    /// The surfaces the match pairs points with.
    surfaces: SurfaceCache,
    /// Unit direction of every point in the sensor frame, and which are Doppler inliers.
    point_dirs: Vec<Vector2<f64>>,
    inliers: Vec<bool>,
    /// (normal, residual m, variance m²) of every pair of the match's last iteration.
    pairs: Vec<(Vector2<f64>, f64, f64)>,
    noise: Vec<PointNoise>,
    /// Prior: time, µs, position, velocity (world frame).
    prior: (u64, Vector2<f64>, Vector2<f64>),
    /// Frames in a row without a position fix (widens the match's gate).
    frames_lost: u32,
}

impl Awr1843 {
    /// A radar seeing `map`, starting its localization at `start_position_m`; noise from
    /// the stream `"radar"` of `seed`.
    // The scene is taken by value as before (callers hand it over); the radar keeps only
    // its flattened map, ghosts included, so the scene itself is dropped here.
    #[allow(clippy::needless_pass_by_value)]
    pub fn new(
        p: Awr1843Params,
        map: Scene,
        start_position_m: Point2<f64>,
        seed: u64,
    ) -> Result<Self, SensorError> {
        p.validate()?;
        require(
            start_position_m.x.is_finite() && start_position_m.y.is_finite(),
            SENSOR,
            "start_position_m",
            start_position_m.x + start_position_m.y,
            "finite coordinates",
        )?;
        let half = p.half_fov_deg.to_radians();
        let fan = Fan::new(half, p.rays);
        let ray_dirs: Vec<Vector2<f64>> = (0..p.rays)
            .map(|j| Vector2::new(fan.azimuth(j).cos(), fan.azimuth(j).sin()))
            .collect();
        let azimuth_crlb2 = ray_dirs
            .iter()
            .map(|d| {
                (CRLB_BIN_FACTOR * (p.azimuth_resolution_deg.to_radians() / d.x.max(0.2))).powi(2)
            })
            .collect();
        let reflectivity =
            Material::ALL.map(|m| 10f64.powf(m.props().radar_reflectivity_db / 10.0));
        Ok(Self {
            rng: stream(seed, "radar"),
            map: RadarMap::new(&map),
            fan,
            ray_dirs,
            azimuth_crlb2,
            azimuth_floor2: p.azimuth_floor_deg.to_radians().powi(2),
            reflectivity,
            gamma: reflectivity.map(f64::sqrt),
            snr_1m: 10f64.powf(p.snr_1m_db / 10.0),
            ln_pfa: p.false_alarm_probability.ln(),
            returns: FanCast::new(p.rays),
            surfaces: SurfaceCache::new(p.rays, p.icp_gate_m),
            point_dirs: Vec::new(),
            inliers: Vec::new(),
            pairs: Vec::new(),
            noise: Vec::new(),
            prior: (0, start_position_m.coords, Vector2::zeros()),
            frames_lost: 0,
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
    fn measure(&mut self, range_m: f64, ray: usize, inv_sqrt_snr: f64) -> (f64, f64, PointNoise) {
        let dr = self.p.range_resolution_m;
        let azimuth_rad = self.fan.azimuth(ray);
        let sigma_r = CRLB_BIN_FACTOR * dr * inv_sqrt_snr;
        let sigma_a2 = self.azimuth_floor2 + self.azimuth_crlb2[ray] * inv_sqrt_snr * inv_sqrt_snr;
        let (n_r, n_a): (f64, f64) = (
            self.rng.sample(StandardNormal),
            self.rng.sample(StandardNormal),
        );
        let range = Self::on_bins(range_m + sigma_r * n_r, dr).max(dr);
        (
            range,
            azimuth_rad + sigma_a2.sqrt() * n_a,
            PointNoise {
                range_var_m2: sigma_r * sigma_r + dr * dr / 12.0,
                azimuth_var_rad2: sigma_a2,
            },
        )
    }

    /// One frame at the true state `truth`: the point cloud against the map, then the radar's
    /// own localization.
    ///
    /// Ego-velocity: static points obey `v_r,i = −(v_x cos φ_i + v_y sin φ_i)` (sensor frame);
    /// RANSAC over point pairs rejects clutter, least squares over the inliers gives `v` and
    /// its covariance, rotated to the world with the IMU's heading `imu`. Position: the prior
    /// (previous fix propagated with the velocity) is refined by point-to-surface ICP over the
    /// inliers with the heading fixed to the IMU's (see `match_map`); the covariance is the
    /// inverse of the match's information plus the prior's weak `prior_sigma_m`, so
    /// directions the map does not constrain (a bare corridor's axis, a lone end wall's
    /// width) come back with variance ≈ prior_sigma_m², plus the heading's share.
    /// Nearest: the range of the nearest inlier point a second one confirms (see `nearest`).
    pub fn frame(&mut self, truth: &GroundTruth, imu: ImuHeading) -> RadarFrame {
        let origin = truth.position_m;
        self.returns.cast(
            &self.map,
            &self.fan,
            &self.ray_dirs,
            origin,
            truth.heading_rad,
            self.p.max_range_m,
        );
        let v_sensor = self.returns.rot.inverse() * truth.velocity_mps;
        // Room for a return per ray and a few ghosts and false alarms: no reallocation.
        let mut points: Vec<RadarPoint> = Vec::with_capacity(self.p.rays + 16);
        self.noise.clear();
        let mut last: Option<(usize, f64)> = None; // (ray, linear SNR) of the last direct point
        for j in 0..self.p.rays {
            let hit = self.returns.hits[j];
            if hit.distance_m.is_infinite() {
                continue;
            }
            let d = self.returns.dirs[j];
            let cos_inc = hit.normal.dot(&d).abs();
            let snr = self.snr(hit.material, hit.distance_m, cos_inc);
            if !self.detect(snr) {
                continue;
            }
            let radial = -v_sensor.dot(&self.ray_dirs[j]);
            let inv_sqrt_snr = 1.0 / snr.sqrt();
            let (range, azimuth, noise) = self.measure(hit.distance_m, j, inv_sqrt_snr);
            let radial_mps = self.doppler(radial, inv_sqrt_snr);
            match (last, points.last_mut()) {
                // Neighbouring ray in the same range bin: one resolution cell, one point.
                (Some((lj, ls)), Some(prev))
                    if lj + 1 == j
                        && (prev.range_m - range).abs() < 0.5 * self.p.range_resolution_m =>
                {
                    let w = snr / (snr + ls);
                    prev.azimuth_rad += w * (azimuth - prev.azimuth_rad);
                    // The strongest return speaks for the cell (the previous ray's ghost, when
                    // that is the last point, takes the SNR too).
                    if snr > ls {
                        prev.radial_mps = radial_mps;
                        prev.snr = snr;
                    }
                    last = Some((j, snr.max(ls)));
                }
                _ => {
                    points.push(RadarPoint {
                        range_m: range,
                        azimuth_rad: azimuth,
                        radial_mps,
                        snr,
                        ghost: false,
                    });
                    self.noise.push(noise);
                    last = Some((j, snr));
                }
            }
            self.ghost(origin, d, hit, cos_inc, j, radial, &mut points);
        }
        self.clutter(&mut points);
        self.localize(truth.t_us, imu, points)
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
        let snr = specular
            * specular
            * self.snr(second.material, total, second.normal.dot(&bounce).abs());
        if !self.detect(snr) {
            return;
        }
        // The radar cannot tell a ghost from a surface: same noise model as a direct return.
        let inv_sqrt_snr = 1.0 / snr.sqrt();
        let (range, azimuth, noise) = self.measure(total, ray, inv_sqrt_snr);
        let radial_mps = self.doppler(radial, inv_sqrt_snr);
        points.push(RadarPoint {
            range_m: range,
            azimuth_rad: azimuth,
            radial_mps,
            snr,
            ghost: true,
        });
        self.noise.push(noise);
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
            // A false alarm fills one resolution cell uniformly.
            self.noise.push(PointNoise {
                range_var_m2: dr * dr / 12.0,
                azimuth_var_rad2: self.p.azimuth_resolution_deg.to_radians().powi(2) / 12.0,
            });
            let next: f64 = self.rng.random();
            product *= next;
        }
    }

    /// Ego-velocity by RANSAC + least squares: `(v, covariance)` in the sensor frame and the
    /// inlier mask in `inliers` (one entry per point); `None`, and the mask undefined, with
    /// fewer than `min_doppler_inliers` consistent points.
    fn ego_velocity(
        &mut self,
        points: &[RadarPoint],
        dirs: &[Vector2<f64>],
        inliers: &mut Vec<bool>,
    ) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let n = points.len();
        inliers.clear();
        inliers.resize(n, true);
        if n < self.p.min_doppler_inliers {
            return None;
        }
        let thr = self.p.ransac_threshold_mps;
        let count = |v: Vector2<f64>| {
            dirs.iter()
                .zip(points)
                .filter(|(u, p)| (p.radial_mps + u.dot(&v)).abs() <= thr)
                .count()
        };
        let mut best = (0, Vector2::zeros());
        for _ in 0..self.p.ransac_iterations {
            let i = self.rng.random_range(0..n);
            let j = (i + 1 + self.rng.random_range(0..n - 1)) % n;
            let a = Matrix2::from_rows(&[dirs[i].transpose(), dirs[j].transpose()]);
            if a.determinant().abs() < 0.1 {
                continue; // the two directions are too close to separate v_x from v_y
            }
            let Some(inv) = a.try_inverse() else { continue };
            let v = -(inv * Vector2::new(points[i].radial_mps, points[j].radial_mps));
            let c = count(v);
            if c > best.0 {
                best = (c, v);
                // Adaptive stop (Fischler & Bolles): a pair agreeing with ≥ 90 % of the points
                // is an all-inlier pair; the least-squares refit below polishes it.
                if 10 * c >= 9 * n {
                    break;
                }
            }
        }
        for ((k, u), p) in inliers.iter_mut().zip(dirs).zip(points) {
            *k = (p.radial_mps + u.dot(&best.1)).abs() <= thr;
        }
        let (mut ata, mut atb, mut m) = (Matrix2::zeros(), Vector2::zeros(), 0usize);
        for ((u, p), _) in dirs
            .iter()
            .zip(points)
            .zip(inliers.iter())
            .filter(|(_, k)| **k)
        {
            ata += u * u.transpose();
            atb -= u * p.radial_mps;
            m += 1;
        }
        if m < self.p.min_doppler_inliers {
            return None;
        }
        let inv = ata.try_inverse()?;
        let v = inv * atb;
        let rss: f64 = dirs
            .iter()
            .zip(points)
            .zip(inliers.iter())
            .filter(|(_, k)| **k)
            .map(|((u, p), _)| (p.radial_mps + u.dot(&v)).powi(2))
            .sum();
        // Residual variance, at least the Doppler-bin quantization variance Δv²/12.
        let s2 = (rss / (m - 2).max(1) as f64).max(self.p.velocity_resolution_mps.powi(2) / 12.0);
        Some((v, inv * s2))
    }

    /// Ego-velocity, map match and nearest distance for the cloud `points`.
    fn localize(&mut self, t_us: u64, heading: ImuHeading, points: Vec<RadarPoint>) -> RadarFrame {
        let rot = Rotation2::new(heading.rad);
        let (mut dirs, mut inliers) = (
            core::mem::take(&mut self.point_dirs),
            core::mem::take(&mut self.inliers),
        );
        dirs.clear();
        dirs.extend(points.iter().map(|p| unit_at(p.azimuth_rad)));
        let (velocity, velocity_cov) =
            if let Some((v, c)) = self.ego_velocity(&points, &dirs, &mut inliers) {
                let r = rot.matrix();
                (Some(rot * v), r * c * r.transpose())
            } else {
                // Without a velocity no point can be told static: every one is used.
                inliers.fill(true);
                (
                    None,
                    Matrix2::identity() * self.p.unknown_velocity_var_m2ps2,
                )
            };
        let nearest_m = Self::nearest(&points, &dirs, &inliers);

        let (t0, p0, v0) = self.prior;
        let dt = t_us.saturating_sub(t0) as f64 * 1e-6;
        let prior = p0 + velocity.unwrap_or(v0) * dt;
        let matched = self.match_map(prior, heading, &rot, &points, &dirs, &inliers);
        (self.point_dirs, self.inliers) = (dirs, inliers);
        self.frames_lost = if matched.is_some() {
            0
        } else {
            self.frames_lost.saturating_add(1)
        };
        let v_world = velocity.unwrap_or(v0);
        let position = matched.map_or(prior, |(x, _)| x);
        self.prior = (t_us, position, v_world);
        let fix = matched.map(|(x, cov)| RadarFix {
            t_us: t_us + self.p.latency_us,
            t_meas_us: t_us,
            position_m: x,
            velocity_mps: v_world,
            position_var_m2: Vector2::new(cov[(0, 0)], cov[(1, 1)]),
            velocity_var_m2ps2: Vector2::new(velocity_cov[(0, 0)], velocity_cov[(1, 1)]),
        });
        RadarFrame {
            points,
            fix,
            nearest_m,
            position_cov_m2: matched.map(|(_, c)| c),
            velocity_mps: velocity,
        }
    }

    /// ASA's d: the range of the nearest Doppler inlier that a second inlier confirms within
    /// [`NEAREST_CONFIRM_M`]. Surfaces give clusters of returns; a lone false alarm that
    /// happens to pass the Doppler test (about 1 in 20 at rest) is no obstacle.
    fn nearest(points: &[RadarPoint], dirs: &[Vector2<f64>], inliers: &[bool]) -> Option<f64> {
        let at = |i: usize| dirs[i] * points[i].range_m;
        let mut floor_m = f64::NEG_INFINITY;
        loop {
            // The nearest inlier beyond the ones already refused (ties: the first).
            let (i, range_m) = (0..points.len())
                .filter(|&i| inliers[i] && points[i].range_m > floor_m)
                .map(|i| (i, points[i].range_m))
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            let confirmed = (0..points.len()).any(|k| {
                k != i && inliers[k] && (at(k) - at(i)).norm_squared() < NEAREST_CONFIRM_M.powi(2)
            });
            if confirmed {
                return Some(range_m);
            }
            floor_m = range_m;
        }
    }

    /// Point-to-surface ICP of the translation with the heading fixed, from `prior`, over
    /// the points marked in `use_point`; returns the position and its covariance, `None` with
    /// too few pairs.
    ///
    /// Projective association: each point is paired with the surface its own ray meets when
    /// the fan is cast from the estimate (see [`SurfaceCache::pair`]). Pairing by the nearest
    /// surface instead takes end-wall points near a corner for side-wall points once the side
    /// wall is out of view, and pulls the fix across. A point farther from its surface than
    /// the gate is a multipath ghost (beyond it) or an object the map lacks (short of it) and
    /// is left out. Each iteration solves the linear point-to-line problem exactly; iterations
    /// go on while the estimate still moves by 1 cm or more, with the fan recast whenever the
    /// estimate leaves the reach of the cached cast.
    fn match_map(
        &mut self,
        prior: Vector2<f64>,
        heading: ImuHeading,
        rot: &Rotation2<f64>,
        points: &[RadarPoint],
        dirs: &[Vector2<f64>],
        use_point: &[bool],
    ) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let prior_info = Matrix2::identity() / self.p.prior_sigma_m.powi(2);
        let offered = use_point.iter().filter(|u| **u).count();
        let min_pairs = self
            .p
            .min_match_points
            .max((self.p.min_match_fraction * offered as f64).ceil() as usize);
        let map_var = self.p.map_sigma_m.powi(2);
        let heading_var = heading.sigma_rad * heading.sigma_rad;
        let heading = heading.rad;
        let mut gate = (self.p.icp_gate_m * 2f64.powi(self.frames_lost.min(16) as i32))
            .min(self.p.recovery_gate_m.max(self.p.icp_gate_m));
        let mut x = prior;
        let mut result = None;
        for _ in 0..self.p.icp_iterations {
            if !self.surfaces.covers(x, heading) {
                self.surfaces.cast(
                    &self.map,
                    &self.fan,
                    &self.ray_dirs,
                    self.p.max_range_m,
                    x,
                    heading,
                );
            }
            // Information, gradient and the residuals' sensitivity to the heading.
            let (mut info, mut grad, mut tilt) =
                (Matrix2::zeros(), Vector2::zeros(), Vector2::zeros());
            self.pairs.clear();
            for (((p, noise), d), _) in points
                .iter()
                .zip(&self.noise)
                .zip(dirs)
                .zip(use_point)
                .filter(|(_, u)| **u)
            {
                let radial = rot * d;
                let offset = radial * p.range_m;
                let Some((n, e)) =
                    self.surfaces
                        .pair(&self.fan, x + offset, noise.azimuth_var_rad2.sqrt())
                else {
                    continue;
                };
                if e.abs() > gate {
                    continue;
                }
                let cross_n = n.x * radial.y - n.y * radial.x; // n · tangential direction
                let var = n.dot(&radial).powi(2) * noise.range_var_m2
                    + cross_n * cross_n * p.range_m * p.range_m * noise.azimuth_var_rad2
                    + map_var;
                info += n * n.transpose() / var;
                grad += n * (e / var);
                // d e / d heading = n · (offset turned by 90°).
                tilt += n * (n.dot(&Vector2::new(-offset.y, offset.x)) / var);
                self.pairs.push((n, e, var));
            }
            let cov = (info + prior_info).try_inverse()?;
            let step = -(cov * (grad + prior_info * (x - prior)));
            x += step;
            let m = self.pairs.len();
            result = (m >= min_pairs).then(|| {
                let chi2: f64 = self
                    .pairs
                    .iter()
                    .map(|(n, e, var)| (e + n.dot(&step)).powi(2) / var)
                    .sum();
                // Inflated by the normalized residual when the model is optimistic; the
                // heading's share: the solution moves by −cov·tilt per radian of heading.
                let turn = cov * tilt;
                (
                    x,
                    cov * (chi2 / (m.saturating_sub(2).max(1)) as f64).max(1.0)
                        + turn * turn.transpose() * heading_var,
                )
            });
            if step.norm_squared() < 1e-4 {
                break;
            }
            gate = (0.5 * gate).max(0.5 * self.p.icp_gate_m);
        }
        result
    }
}

#[cfg(test)]
mod tests;
