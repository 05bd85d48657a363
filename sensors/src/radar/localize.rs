//! The radar's localization on a point cloud: Doppler ego-velocity, the nearest obstacle and
//! the map match. It reads only what an AWR1843 reports per point (range, azimuth, Doppler,
//! SNR), so it runs the same on a simulated [`RadarCloud`] and on one from a real radar.

use feel_fusion::RadarFix;
use nalgebra::{Matrix2, Point2, Rotation2, Vector2};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::map::{self, Fan, FanCast, RadarMap};
use super::{
    Awr1843Params, AzimuthTerms, ImuHeading, MountPose, NoiseModel, RadarCloud, RadarFrame,
    RadarPoint, SENSOR, unit_at,
};
use crate::error::{SensorError, positive, probability, require};
use crate::geometry::Scene;
use crate::rng::{Draws, Keyed};

/// Distance within which a second return must confirm the nearest one before it counts as an
/// obstacle for ASA, m (five range bins).
const NEAREST_CONFIRM_M: f64 = 0.2;

/// How many RANSAC bands (`ransac_threshold_mps`) a point's Doppler must be off the fitted
/// ego-velocity before it counts as moving for [`RadarFrame::nearest_moving_m`]. Static
/// points reach one band: their Doppler is on 0.1 m/s bins, with azimuth noise, and the
/// mask of RANSAC's best pair left out two neighbours on a wall at 3.2 m, which then
/// confirmed each other as a "mover" (the cluttered drive of the walking-person test, frame
/// 11, whose static residuals from the refit reach 0.125 m/s). Two bands (0.24 m/s) leave
/// them out; a mover needs that much radial speed of its own to be seen.
const MOVING_BANDS: f64 = 2.0;

/// Parameters of the radar's localization: what our processing chooses, not what the part
/// does (that is [`Awr1843Params`]). `Default`: the values the simulated office was tuned
/// with (reasons at each field).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadarProcessingParams {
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
    /// Widest first-iteration gate, m: once frames have gone without a fix for longer
    /// than `occlusion_hold_s`, the gate doubles for each of them, up to this, so a match
    /// that lost track can find the map again.
    pub recovery_gate_m: f64,
    /// How long frames may go without a fix before the gate widens, s: a shorter outage is
    /// taken for people hiding part of the view, and the gate stays at `icp_gate_m`. 0.5 s
    /// is the longest a passer-by hides a line of sight: a body 0.5 m across (the movers'
    /// people) at walking speeds of 1–1.5 m/s (Knoblauch, Pietrucha & Nitzburg, "Field
    /// studies of pedestrian walking speed", TRR 1538, 1996). `None`: the gate widens from
    /// the first frame without a fix, which at 130 Hz makes it 2 m after 15 ms; in the busy
    /// office as planned, where people hide most of the room for a frame or two, a match so
    /// widened jumped to an alignment 1.9 m off in 7 of 16 seeds (docs/as-built.md).
    pub occlusion_hold_s: Option<f64>,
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
    /// Solution remapping (Zhang, Kaess & Singh, "On degeneracy of optimization-based state
    /// estimation problems", ICRA 2016), m: an ICP step leaves alone each direction that the
    /// pairs pin down less well than this σ (information below 1/σ²), so the estimate keeps
    /// its prior's value there. `None` (the default): every direction moves. Measured
    /// (docs/as-built.md): `Some(0.0125)` keeps the busy office's match as built in 12 of 16
    /// seeds against 11, but in the corridor, whose side walls give the position across
    /// only through the points' azimuths (about 2000 m⁻² a frame), it leaves that to the
    /// prior (IMU-radar 2 → 19 cm): for rooms with people in view, not for corridors.
    pub remap_sigma_m: Option<f64>,
}

impl Default for RadarProcessingParams {
    fn default() -> Self {
        Self {
            ransac_iterations: 16,
            ransac_threshold_mps: 0.12,
            min_doppler_inliers: 4,
            icp_iterations: 6,
            icp_gate_m: 0.5,
            recovery_gate_m: 2.0,
            occlusion_hold_s: Some(0.5),
            prior_sigma_m: 1.0,
            map_sigma_m: 0.02,
            min_match_points: 4,
            min_match_fraction: 0.3,
            unknown_velocity_var_m2ps2: 100.0,
            remap_sigma_m: None,
        }
    }
}

impl RadarProcessingParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SensorError> {
        for (field, value) in [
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
            ("remap_sigma_m", self.remap_sigma_m),
            ("occlusion_hold_s", self.occlusion_hold_s),
        ] {
            if let Some(value) = value {
                positive(SENSOR, field, value)?;
            }
        }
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

/// Per-point noise of a detection, for the map match's weights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct PointNoise {
    /// Range variance, m².
    pub(super) range_var_m2: f64,
    /// Azimuth variance of a single return's point, rad²: what decides whether the point
    /// may pair with a surface near a corner.
    pub(super) azimuth_var_rad2: f64,
    /// Azimuth variance the point carries in the match's weights, rad²: the single return's
    /// plus the share of a merged cell (see `NoiseModel::merge_var_rad2`).
    pub(super) weight_azimuth_var_rad2: f64,
}

impl PointNoise {
    /// The noise of a point the radar reports with linear SNR `snr` at an azimuth where the
    /// part's documented model `model` (see [`NoiseModel`]) has the azimuth terms `terms`
    /// ([`NoiseModel::reported_azimuth_terms`] at the azimuth's cosine). The host cannot tell ghosts
    /// and clutter from surfaces: one model for all. A missing (NaN) or non-positive SNR
    /// counts as the smallest positive one, so the point keeps no weight in the match.
    #[inline]
    pub(super) fn of(model: &NoiseModel, snr: f64, terms: AzimuthTerms) -> Self {
        let inv_sqrt_snr = 1.0 / snr.max(f64::MIN_POSITIVE).sqrt();
        let azimuth_var_rad2 = terms.var_rad2(inv_sqrt_snr);
        Self {
            range_var_m2: model.range_var_m2(model.range_sigma_m(inv_sqrt_snr)),
            azimuth_var_rad2,
            weight_azimuth_var_rad2: azimuth_var_rad2 + terms.cell2,
        }
    }
}

/// The azimuths of the part's angle-FFT grid with their unit vectors and azimuth noise terms,
/// computed once: a reported azimuth on the grid (every one, from the part) takes them from
/// here, the same values computing them gives; one off the grid has them computed.
#[derive(Clone, Debug)]
struct AzimuthGrid {
    /// N_fft / 2: grid bins per unit of sin φ.
    bins_per_sine: f64,
    /// Per grid azimuth: itself, rad, its unit vector and its terms.
    entries: Vec<(f64, Vector2<f64>, AzimuthTerms)>,
}

impl AzimuthGrid {
    fn new(part: &Awr1843Params, model: &NoiseModel) -> Self {
        let entries = part
            .grid_azimuths()
            .into_iter()
            .map(|a| {
                let u = unit_at(a);
                (a, u, model.reported_azimuth_terms(u.x))
            })
            .collect();
        Self {
            bins_per_sine: 0.5 * f64::from(part.angle_fft_bins),
            entries,
        }
    }

    /// The unit vector of azimuth `a`, rad, and the azimuth terms there.
    #[inline]
    fn at(&self, model: &NoiseModel, a: f64) -> (Vector2<f64>, AzimuthTerms) {
        self.on_grid(a).unwrap_or_else(|| {
            let u = unit_at(a);
            (u, model.reported_azimuth_terms(u.x))
        })
    }

    /// The table's unit vector and terms of `a` if it is a grid azimuth.
    #[inline]
    fn on_grid(&self, a: f64) -> Option<(Vector2<f64>, AzimuthTerms)> {
        // The grid bin from sin a to 7e-4 (a − a³/6 + a⁵/120, |a| ≤ 1.2: 0.02 of a bin of
        // the default 64), then the exact test.
        let x2 = a * a;
        let sine = a * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0));
        let k = (sine + 1.0) * self.bins_per_sine + 0.5;
        if !(0.0..self.entries.len() as f64).contains(&k) {
            return None;
        }
        let (grid, u, terms) = self.entries[k as u32 as usize];
        (grid == a).then_some((u, terms))
    }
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

    /// The line point `world` is paired with, as (normal, signed distance m): that of the
    /// ray through it (seen from `origin`), or on a disc the nearest of that ray's and its
    /// neighbours' tangent lines. `None`: outside the fan, nothing there, a ray beside an
    /// edge, or one within `corner_clearance_rays` rays of a corner ([`PAIRING_SIGMAS`] σ of
    /// the point's azimuth noise, see [`MatchPoint`]). There the point could lie on either surface, and pairing it with the one the
    /// estimate favours only reinforces the estimate's error: with one ray of margin, end-wall
    /// points a few σ of azimuth noise from a corner were paired with the side wall as the
    /// side walls left the fan, and gave fixes 0.3 m off across the room with σ 0.06 m.
    fn pair(
        &self,
        fan: &Fan,
        world: Vector2<f64>,
        corner_clearance_rays: f64,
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
        let j = index as u32 as usize; // in [0, rays): through u32, a cheaper conversion
        let line = &self.lines[j];
        if !line.interior || f64::from(line.corner_clearance) < corner_clearance_rays {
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

/// What one frame's map match did, for seeing why a frame has a fix or none (`feel run
/// --samples`' `radar_match.csv`, docs/formats.md).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MatchSummary {
    /// Points offered to the match: the Doppler inliers (every point when the ego-velocity fit
    /// failed).
    pub offered: u32,
    /// Pairs a fix needs: `min_match_points`, or `min_match_fraction` of `offered` if more.
    pub needed: u32,
    /// The first iteration's gate, m: `icp_gate_m`, doubled for each frame in a row without
    /// a fix once `occlusion_hold_s` has run out, up to `recovery_gate_m`.
    pub gate_m: f64,
    /// ICP iterations run (at most `icp_iterations`; fewer when one moved the estimate by
    /// under 1 cm).
    pub iterations: u32,
    /// Pairs in the last iteration.
    pub paired: u32,
    /// How far the last iteration moved the estimate, m.
    pub last_step_m: f64,
}

/// A map match's fix: the position, m, its covariance without the heading's share, m², and
/// how the position moves per radian of heading, m/rad (less the sign: it moves by −turn).
type MatchFix = (Vector2<f64>, Matrix2<f64>, Vector2<f64>);

/// A point offered to the map match, as every ICP iteration uses it.
#[derive(Clone, Copy, Debug)]
struct MatchPoint {
    /// Its index in the cloud.
    index: usize,
    /// Unit direction of its ray, world frame.
    radial: Vector2<f64>,
    /// Its offset from the sensor, world frame, m.
    offset: Vector2<f64>,
    /// Range, m.
    range_m: f64,
    noise: PointNoise,
    /// [`PAIRING_SIGMAS`] σ of its azimuth noise, in rays: the clearance from a corner the
    /// surface under it needs (see [`SurfaceCache::pair`]).
    corner_clearance_rays: f64,
}

/// The radar's localization: Doppler ego-velocity, ASA's nearest obstacle and the match of
/// each point cloud against the map, for clouds from [`super::Awr1843::cloud`] or a real
/// AWR1843.
#[derive(Clone, Debug)]
pub struct RadarLocalizer {
    /// The part that measured the clouds: field of view, range, bins, noise model, latency.
    part: Awr1843Params,
    p: RadarProcessingParams,
    /// The part's measurement noise, for the points' weights.
    model: NoiseModel,
    /// The part's azimuth grid, for the points' directions and weights.
    grid: AzimuthGrid,
    /// Its random stream: RANSAC's draws keyed by the cloud's instant.
    keyed: Keyed,
    /// RANSAC's draws for the cloud being processed.
    rng: Draws,
    map: RadarMap,
    fan: Fan,
    /// Sensor-frame unit direction of every ray of the match's fan.
    ray_dirs: Vec<Vector2<f64>>,
    /// The surfaces the match pairs points with.
    surfaces: SurfaceCache,
    // Per-frame scratch.
    /// Unit direction of every point in the sensor frame, and which are Doppler inliers.
    point_dirs: Vec<Vector2<f64>>,
    inliers: Vec<bool>,
    /// Every point's noise.
    point_noise: Vec<PointNoise>,
    /// The point of every pair of the match's last iteration.
    pairs: Vec<usize>,
    /// The points offered to the match.
    match_points: Vec<MatchPoint>,
    /// Indices of the points a nearest-return search runs over (reused).
    members: Vec<usize>,
    /// Prior: time, µs, position, velocity (world frame).
    prior: (u64, Vector2<f64>, Vector2<f64>),
    /// Frames in a row without a position fix (they widen the match's gate).
    frames_lost: u32,
    /// The instant of the first of those frames, µs (`None` while fixes come): how long
    /// the outage has lasted, for `occlusion_hold_s`.
    lost_since_us: Option<u64>,
    /// The radar's calibrated pose on the vehicle.
    mount: MountPose,
}

impl RadarLocalizer {
    /// The localization of clouds from the radar `part` against `map`, starting at
    /// `start_position_m` (m, world frame); RANSAC draws from the stream
    /// `"radar-processing"` of `seed`. The match casts its own fan over the part's rays and
    /// field of view.
    pub fn new(
        part: &Awr1843Params,
        p: RadarProcessingParams,
        map: &Scene,
        start_position_m: Point2<f64>,
        seed: u64,
    ) -> Result<Self, SensorError> {
        part.validate()?;
        p.validate()?;
        require(
            start_position_m.x.is_finite() && start_position_m.y.is_finite(),
            SENSOR,
            "start_position_m",
            start_position_m.x + start_position_m.y,
            "finite coordinates",
        )?;
        let fan = Fan::new(part.half_fov_deg.to_radians(), part.rays);
        let keyed = Keyed::new(seed, "radar-processing");
        let model = NoiseModel::new(part);
        Ok(Self {
            grid: AzimuthGrid::new(part, &model),
            model,
            rng: keyed.draws(0, 0),
            keyed,
            map: RadarMap::new(map),
            ray_dirs: fan.directions(),
            fan,
            surfaces: SurfaceCache::new(part.rays, p.icp_gate_m),
            point_dirs: Vec::new(),
            inliers: Vec::new(),
            point_noise: Vec::new(),
            pairs: Vec::new(),
            match_points: Vec::new(),
            members: Vec::new(),
            prior: (0, start_position_m.coords, Vector2::zeros()),
            frames_lost: 0,
            lost_since_us: None,
            mount: MountPose::AT_REFERENCE,
            part: *part,
            p,
        })
    }

    /// The same localization for a radar at the calibrated pose `mount` on the vehicle (the
    /// default is [`MountPose::AT_REFERENCE`]): it turns the cloud by the mount's yaw, and
    /// reports the reference point's position and velocity, the lever arm and its ω × r
    /// taken off.
    #[must_use]
    pub fn with_mount(mut self, mount: MountPose) -> Self {
        self.mount = mount;
        self
    }

    /// The noise the match gives `point` (see [`PointNoise::of`]).
    #[cfg(test)]
    pub(super) fn point_noise(&self, point: &RadarPoint) -> PointNoise {
        let (_, terms) = self.grid.at(&self.model, point.azimuth_rad);
        PointNoise::of(&self.model, point.snr, terms)
    }

    /// Indices (into the last processed cloud's points) of the points its map match paired
    /// with a surface of the map in its last iteration: the rest fell outside the gate
    /// (ghosts, objects the map lacks) or met no surface.
    pub fn paired(&self) -> impl Iterator<Item = usize> + '_ {
        self.pairs.iter().copied()
    }

    /// Ego-velocity, map match and nearest distance for `cloud`, with the IMU's heading
    /// and yaw rate `heading`; position and velocity are the vehicle reference point's (see
    /// [`RadarLocalizer::with_mount`]), the nearest distances the radar's.
    ///
    /// Ego-velocity: static points obey `v_r,i = −(v_x cos φ_i + v_y sin φ_i)` (sensor frame);
    /// RANSAC over point pairs rejects clutter, least squares over the inliers gives `v` and its
    /// covariance, rotated to the world with `heading` plus the mount's yaw, less the lever
    /// arm's ω × r. Position: the prior (previous fix
    /// propagated with the velocity) is refined by point-to-surface ICP over the inliers with the
    /// heading fixed to the IMU's (see `match_map`), each point weighted by the noise the part's
    /// documented model gives its reported SNR and azimuth φ (range variance (0.551·Δr/√SNR)² +
    /// Δr²/12, azimuth variance floor² + (0.551·res/max(cos φ, 0.2))²/SNR, from [`Awr1843Params`];
    /// ghosts and clutter alike); the covariance is the inverse of the match's information plus the
    /// prior's weak `prior_sigma_m`, so directions the map does not constrain (a bare corridor's
    /// axis, a lone end wall's width) come back with variance ≈ prior_sigma_m², plus the heading's
    /// share. Nearest: the range of the nearest inlier point a second one confirms (see `nearest`);
    /// nearest moving: the same over the Doppler outliers, confirmed by one of like Doppler.
    /// The fix is stamped `cloud.t_us` (measurement) and `cloud.t_us` + the part's `latency_us`
    /// (available).
    pub fn process(&mut self, cloud: RadarCloud, heading: ImuHeading) -> RadarFrame {
        let RadarCloud { t_us, points } = cloud;
        self.rng = self.keyed.draws(t_us, 0);
        // The radar's boresight and where it sits, world frame.
        let sensor_heading = ImuHeading {
            rad: heading.rad + self.mount.yaw_rad,
            ..heading
        };
        let lever = self.mount.lever_arm_world(heading.rad);
        let rot = Rotation2::new(sensor_heading.rad);
        let (mut dirs, mut inliers) = (
            core::mem::take(&mut self.point_dirs),
            core::mem::take(&mut self.inliers),
        );
        dirs.clear();
        self.point_noise.clear();
        for p in &points {
            let (u, terms) = self.grid.at(&self.model, p.azimuth_rad);
            dirs.push(u);
            self.point_noise
                .push(PointNoise::of(&self.model, p.snr, terms));
        }
        let mut v_sensor = None;
        let (velocity, velocity_cov) =
            if let Some((v, c)) = self.ego_velocity(&points, &dirs, &mut inliers) {
                v_sensor = Some(v);
                let r = rot.matrix();
                let turn = self
                    .mount
                    .turn_velocity(heading.rad, heading.yaw_rate_radps);
                (Some(rot * v - turn), r * c * r.transpose())
            } else {
                // Without a velocity no point can be told static: every one is used.
                inliers.fill(true);
                (
                    None,
                    Matrix2::identity() * self.p.unknown_velocity_var_m2ps2,
                )
            };
        let mut members = core::mem::take(&mut self.members);
        members.clear();
        members.extend((0..points.len()).filter(|&i| inliers[i]));
        let nearest_m = Self::nearest(&points, &dirs, &members, |_, _| true);
        // Moving: a residual from the fitted ego-velocity beyond MOVING_BANDS RANSAC bands
        // (without an ego-velocity nothing can be told moving). Few points move: the search
        // runs over those alone.
        let thr = self.p.ransac_threshold_mps;
        let nearest_moving_m =
            v_sensor.and_then(|v| {
                members.clear();
                members.extend((0..points.len()).filter(|&i| {
                    (points[i].radial_mps + dirs[i].dot(&v)).abs() > MOVING_BANDS * thr
                }));
                Self::nearest(&points, &dirs, &members, |i, k| {
                    (points[i].radial_mps - points[k].radial_mps).abs() <= thr
                })
            });
        self.members = members;

        let (t0, p0, v0) = self.prior;
        let dt = t_us.saturating_sub(t0) as f64 * 1e-6;
        let prior = p0 + velocity.unwrap_or(v0) * dt;
        let gate = self.first_gate_m(t_us);
        let (matched, summary) = self.match_map(
            gate,
            prior + lever,
            sensor_heading,
            &rot,
            &points,
            &dirs,
            &inliers,
        );
        let matched = matched.map(|(x, cov, turn)| {
            // The reference point, and the heading's share of its covariance: the fix
            // moves by −(turn + ẑ × r) per radian of heading error.
            let g = turn + Vector2::new(-lever.y, lever.x);
            let heading_var = heading.sigma_rad * heading.sigma_rad;
            (x - lever, cov + g * g.transpose() * heading_var)
        });
        (self.point_dirs, self.inliers) = (dirs, inliers);
        (self.frames_lost, self.lost_since_us) = if matched.is_some() {
            (0, None)
        } else {
            (
                self.frames_lost.saturating_add(1),
                self.lost_since_us.or(Some(t_us)),
            )
        };
        let v_world = velocity.unwrap_or(v0);
        let position = matched.map_or(prior, |(x, _)| x);
        self.prior = (t_us, position, v_world);
        let fix = matched.map(|(x, cov)| RadarFix {
            t_us: t_us + self.part.latency_us,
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
            nearest_moving_m,
            position_cov_m2: matched.map(|(_, c)| c),
            velocity_mps: velocity,
            match_summary: Some(summary),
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
        let s2 =
            (rss / (m - 2).max(1) as f64).max(self.part.velocity_resolution_mps.powi(2) / 12.0);
        Some((v, inv * s2))
    }

    /// The range of the nearest point among `members` (indices into `points`) that a second one
    /// `agree`ing with it confirms within [`NEAREST_CONFIRM_M`]. ASA's d takes the Doppler
    /// inliers, all agreeing: surfaces give clusters of returns; a lone false alarm that
    /// happens to pass the Doppler test (about 1 in 20 at rest) is no obstacle. The nearest
    /// mover takes the outliers, agreeing when their radial velocities are within the
    /// RANSAC band of each other (one body's returns share its velocity; two false alarms
    /// rarely do).
    fn nearest(
        points: &[RadarPoint],
        dirs: &[Vector2<f64>],
        members: &[usize],
        agree: impl Fn(usize, usize) -> bool,
    ) -> Option<f64> {
        let at = |i: usize| dirs[i] * points[i].range_m;
        let mut floor_m = f64::NEG_INFINITY;
        loop {
            // The nearest member beyond the ones already refused (ties: the first).
            let (i, range_m) = members
                .iter()
                .filter(|&&i| points[i].range_m > floor_m)
                .map(|&i| (i, points[i].range_m))
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            let confirmed = members.iter().any(|&k| {
                k != i && agree(i, k) && (at(k) - at(i)).norm_squared() < NEAREST_CONFIRM_M.powi(2)
            });
            if confirmed {
                return Some(range_m);
            }
            floor_m = range_m;
        }
    }

    /// The match's first-iteration gate for the frame at `t_us`, m: `icp_gate_m`, doubled
    /// for each frame without a fix since the last fix once the first of them is
    /// `occlusion_hold_s` or more before `t_us`, up to `recovery_gate_m`.
    fn first_gate_m(&self, t_us: u64) -> f64 {
        let held = match (self.p.occlusion_hold_s, self.lost_since_us) {
            (Some(hold_s), Some(since_us)) => {
                (t_us.saturating_sub(since_us) as f64) * 1e-6 < hold_s
            }
            _ => false,
        };
        let widening = if held {
            1.0
        } else {
            2f64.powi(self.frames_lost.min(16) as i32)
        };
        (self.p.icp_gate_m * widening).min(self.p.recovery_gate_m.max(self.p.icp_gate_m))
    }

    /// Point-to-surface ICP of the radar's translation with its heading fixed, from `prior`,
    /// over the points marked in `use_point`, with the first iteration's gate `gate` (m, see
    /// [`RadarLocalizer::first_gate_m`]); returns the position, its covariance without the
    /// heading's share, and how it moves per radian of heading (less the sign: the solution
    /// moves by −turn), `None` with too few pairs; and what the match did.
    ///
    /// Projective association: each point is paired with the surface its own ray meets when
    /// the fan is cast from the estimate (see [`SurfaceCache::pair`]). Pairing by the nearest
    /// surface instead takes end-wall points near a corner for side-wall points once the side
    /// wall is out of view, and pulls the fix across. A point farther from its surface than
    /// the gate is a multipath ghost (beyond it) or an object the map lacks (short of it) and
    /// is left out. Each iteration solves the linear point-to-line problem exactly; iterations
    /// go on while the estimate still moves by 1 cm or more, with the fan recast whenever the
    /// estimate leaves the reach of the cached cast.
    #[allow(
        clippy::too_many_arguments,
        reason = "the frame's values process() already computed, passed rather than recomputed"
    )]
    fn match_map(
        &mut self,
        mut gate: f64,
        prior: Vector2<f64>,
        heading: ImuHeading,
        rot: &Rotation2<f64>,
        points: &[RadarPoint],
        dirs: &[Vector2<f64>],
        use_point: &[bool],
    ) -> (Option<MatchFix>, MatchSummary) {
        let prior_info = Matrix2::identity() / self.p.prior_sigma_m.powi(2);
        let remap_min_info = self.p.remap_sigma_m.map(|sigma| sigma.powi(-2));
        let offered = use_point.iter().filter(|u| **u).count();
        let min_pairs = self
            .p
            .min_match_points
            .max((self.p.min_match_fraction * offered as f64).ceil() as usize);
        let map_var = self.p.map_sigma_m.powi(2);
        let heading = heading.rad;
        // What of each point offered stays the same from iteration to iteration.
        self.match_points.clear();
        self.match_points.extend(
            points
                .iter()
                .zip(&self.point_noise)
                .zip(dirs)
                .zip(use_point)
                .enumerate()
                .filter(|(_, (_, u))| **u)
                .map(|(index, (((p, noise), d), _))| {
                    let radial = rot * d;
                    MatchPoint {
                        index,
                        radial,
                        offset: radial * p.range_m,
                        range_m: p.range_m,
                        noise: *noise,
                        corner_clearance_rays: PAIRING_SIGMAS
                            * noise.azimuth_var_rad2.sqrt()
                            * self.fan.rays_per_rad,
                    }
                }),
        );
        let mut summary = MatchSummary {
            offered: offered as u32,
            needed: min_pairs as u32,
            gate_m: gate,
            ..MatchSummary::default()
        };
        let mut last_step2 = 0.0;
        let mut x = prior;
        let mut result = None;
        for _ in 0..self.p.icp_iterations {
            if !self.surfaces.covers(x, heading) {
                self.surfaces.cast(
                    &self.map,
                    &self.fan,
                    &self.ray_dirs,
                    self.part.max_range_m,
                    x,
                    heading,
                );
            }
            // Information, gradient, the residuals' sensitivity to the heading, and their
            // weighted sum of squares Σ e²/var.
            let (mut info, mut grad, mut tilt, mut sum_squares) =
                (Matrix2::zeros(), Vector2::zeros(), Vector2::zeros(), 0.0);
            self.pairs.clear();
            for m in &self.match_points {
                let Some((n, e)) =
                    self.surfaces
                        .pair(&self.fan, x + m.offset, m.corner_clearance_rays)
                else {
                    continue;
                };
                if e.abs() > gate {
                    continue;
                }
                let (radial, range_m) = (m.radial, m.range_m);
                let cross_n = n.x * radial.y - n.y * radial.x; // n · tangential direction
                let var = n.dot(&radial).powi(2) * m.noise.range_var_m2
                    + cross_n * cross_n * range_m * range_m * m.noise.weight_azimuth_var_rad2
                    + map_var;
                info += n * n.transpose() / var;
                grad += n * (e / var);
                sum_squares += e * e / var;
                // d e / d heading = n · (offset turned by 90°).
                tilt += n * (n.dot(&Vector2::new(-m.offset.y, m.offset.x)) / var);
                self.pairs.push(m.index);
            }
            let Some(cov) = (info + prior_info).try_inverse() else {
                return (None, summary);
            };
            let mut step = -(cov * (grad + prior_info * (x - prior)));
            if let Some(min_info) = remap_min_info {
                step = remapped(step, &info, min_info);
            }
            x += step;
            let m = self.pairs.len();
            last_step2 = step.norm_squared();
            summary.iterations += 1;
            summary.paired = m as u32;
            result = (m >= min_pairs).then(|| {
                // Σ (e + n·step)²/var over the pairs, expanded: no second pass over them.
                let chi2 = sum_squares + 2.0 * step.dot(&grad) + step.dot(&(info * step));
                // Inflated by the normalized residual when the model is optimistic; the
                // solution moves by −cov·tilt per radian of heading.
                (
                    x,
                    cov * (chi2 / (m.saturating_sub(2).max(1)) as f64).max(1.0),
                    cov * tilt,
                )
            });
            if last_step2 < 1e-4 {
                break;
            }
            gate = (0.5 * gate).max(0.5 * self.p.icp_gate_m);
        }
        summary.last_step_m = last_step2.sqrt();
        (result, summary)
    }
}

/// `step` without its components along the eigenvectors of the information `info` whose
/// eigenvalue is below `min_info` (Zhang et al. 2016's solution remapping).
fn remapped(step: Vector2<f64>, info: &Matrix2<f64>, min_info: f64) -> Vector2<f64> {
    let eigen = nalgebra::SymmetricEigen::new(*info);
    eigen
        .eigenvalues
        .iter()
        .zip(eigen.eigenvectors.column_iter())
        .filter(|(value, _)| **value < min_info)
        .fold(step, |step, (_, v)| step - v * v.dot(&step))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gate_holds_through_an_occlusion_then_widens_frame_by_frame() {
        let scene = Scene::default();
        let part = Awr1843Params::default();
        let localizer = |occlusion_hold_s| {
            let p = RadarProcessingParams {
                occlusion_hold_s,
                ..RadarProcessingParams::default()
            };
            RadarLocalizer::new(&part, p, &scene, Point2::origin(), 1).unwrap()
        };
        // The first frame without a fix at 1 s; then k more at 130 Hz.
        let since_us = 1_000_000;
        let at = |k: u32| since_us + u64::from(k) * 1_000_000 / 130;
        let mut held = localizer(Some(0.5));
        let mut at_once = localizer(None);
        for k in 1..=80 {
            for l in [&mut held, &mut at_once] {
                (l.frames_lost, l.lost_since_us) = (k, Some(since_us));
            }
            // 0.5 m · 2^k up to 2 m at once; with the hold, 0.5 m for 0.5 s (frame 65 is
            // the first at or after it, 500 ms), then the same.
            let widened = (0.5 * 2f64.powi(k as i32)).min(2.0);
            assert_eq!(at_once.first_gate_m(at(k)), widened, "frame {k}");
            let expected = if k < 65 { 0.5 } else { widened };
            assert_eq!(held.first_gate_m(at(k)), expected, "frame {k}, held");
        }
        // While fixes come, the plain gate.
        held.lost_since_us = None;
        held.frames_lost = 0;
        assert_eq!(held.first_gate_m(at(100)), 0.5);
    }

    #[test]
    fn remapping_takes_out_the_weak_eigendirection() {
        // Information 100 m⁻² along 30° and 10⁴ across it: at a threshold of 1000 the step
        // loses its component along v = (cos 30°, sin 30°), s − v (v·s); below both
        // eigenvalues it is kept as it is, above both it is gone.
        let v = Vector2::new(30f64.to_radians().cos(), 30f64.to_radians().sin());
        let w = Vector2::new(-v.y, v.x);
        let info = v * v.transpose() * 100.0 + w * w.transpose() * 1e4;
        let step = Vector2::new(0.3, -0.2);
        let expected = step - v * v.dot(&step);
        assert!((remapped(step, &info, 1000.0) - expected).norm() < 1e-12);
        assert_eq!(remapped(step, &info, 50.0), step);
        assert!(remapped(step, &info, 2e4).norm() < 1e-12);
        // A σ of zero or less would call every direction weak: refused, naming the field.
        for sigma in [0.0, -0.01, f64::NAN] {
            let q = RadarProcessingParams {
                remap_sigma_m: Some(sigma),
                ..RadarProcessingParams::default()
            };
            let error = q.validate().unwrap_err().to_string();
            assert!(error.contains("`remap_sigma_m`"), "{error}");
        }
    }

    #[test]
    fn grid_azimuths_take_what_computing_them_gives() {
        // Every grid azimuth, and azimuths beside them and off the field of view: the unit
        // vector and terms of `AzimuthGrid::at` are those of `unit_at` and the model, bit for
        // bit, from the table on the grid and computed off it.
        let part = Awr1843Params::default();
        let model = NoiseModel::new(&part);
        let grid = AzimuthGrid::new(&part, &model);
        assert_eq!(grid.entries.len(), 65);
        let beside = |a: f64| [a, a + 1e-12, a - 0.004, a + 0.011];
        let on_grid = part.grid_azimuths();
        // The table serves every grid azimuth inside ±1.2 rad (the field of view and more).
        let inside: Vec<&f64> = on_grid.iter().filter(|a| a.abs() <= 1.2).collect();
        assert!(inside.len() > 50);
        assert!(inside.iter().all(|&&a| grid.on_grid(a).is_some()));
        let mut azimuths: Vec<f64> = on_grid.into_iter().flat_map(beside).collect();
        azimuths.extend([-3.0, -1.5, 0.0, 1.3, 2.9, f64::NAN]);
        for a in azimuths {
            let (u, terms) = grid.at(&model, a);
            let expected = unit_at(a);
            assert_eq!(u.x.to_bits(), expected.x.to_bits(), "{a}");
            assert_eq!(u.y.to_bits(), expected.y.to_bits(), "{a}");
            assert_eq!(terms, model.reported_azimuth_terms(expected.x), "{a}");
        }
        // Without the grid nothing is tabulated.
        let off = Awr1843Params {
            angle_fft_bins: 0,
            ..part
        };
        assert!(AzimuthGrid::new(&off, &model).entries.is_empty());
    }
}
