//! The radar's view of the map, built once: the scene flattened into edges and discs, and a fan
//! caster that intersects the whole ray fan with each primitive over the rays it subtends (no
//! per-ray search structure). The same cast serves the simulated returns and the map match's
//! association (each point is paired with the surface its own ray meets).

use nalgebra::{Point2, Rotation2, Vector2};

use crate::floor;
use crate::geometry::{
    Material, Scene, cross, facing_normal, ray_circle, ray_segment, ray_segment_from,
    ray_segment_within, signed_area,
};

/// A straight edge of the map.
#[derive(Clone, Copy, Debug)]
struct Edge {
    a: Point2<f64>,
    b: Point2<f64>,
    /// Outward unit normal of a closed outline's edge (seen only from outside); `None` for a
    /// thin wall, seen from both sides.
    outward: Option<Vector2<f64>>,
    material: Material,
}

impl Edge {
    fn new(
        a: Point2<f64>,
        b: Point2<f64>,
        outward: Option<Vector2<f64>>,
        material: Material,
    ) -> Self {
        Self {
            a,
            b,
            outward,
            material,
        }
    }

    /// Whether the edge is the back face of a closed outline seen from `rel_a` (its start
    /// relative to the viewpoint): such an edge is never the first surface a ray from
    /// outside meets.
    #[inline]
    fn back_face(&self, rel_a: Vector2<f64>) -> bool {
        self.outward.is_some_and(|n| n.dot(&rel_a) >= 0.0)
    }
}

/// A round obstacle of the map.
#[derive(Clone, Copy, Debug)]
struct Disc {
    center: Point2<f64>,
    radius_m: f64,
    material: Material,
}

/// The nearest ray hit found so far for one ray of the fan.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FanHit {
    /// Distance, m (`f64::INFINITY`: no hit yet).
    pub distance_m: f64,
    /// Unit surface normal facing the sensor.
    pub normal: Vector2<f64>,
    /// Material hit.
    pub material: Material,
    /// Which primitive of the map was hit (edges first, then discs; `u32::MAX`: none).
    pub surface: u32,
}

impl FanHit {
    pub(crate) const NONE: FanHit = FanHit {
        distance_m: f64::INFINITY,
        normal: Vector2::new(0.0, 0.0),
        material: Material::Concrete,
        surface: u32::MAX,
    };
}

/// One cast of the fan from a pose: every ray's world-frame direction and its hit (scratch
/// reused from cast to cast).
#[derive(Clone, Debug)]
pub(crate) struct FanCast {
    /// World-frame unit direction of every ray.
    pub dirs: Vec<Vector2<f64>>,
    /// What every ray meets.
    pub hits: Vec<FanHit>,
    /// Sensor to world rotation of the last cast.
    pub rot: Rotation2<f64>,
}

impl FanCast {
    /// Room for `rays` rays.
    pub(crate) fn new(rays: usize) -> Self {
        Self {
            dirs: vec![Vector2::zeros(); rays],
            hits: vec![FanHit::NONE; rays],
            rot: Rotation2::identity(),
        }
    }

    /// Casts the fan of `ray_dirs` (sensor frame) from `origin` at `heading_rad` into `map`.
    pub(crate) fn cast(
        &mut self,
        map: &RadarMap,
        fan: &Fan,
        ray_dirs: &[Vector2<f64>],
        origin: Point2<f64>,
        heading_rad: f64,
        max_m: f64,
    ) {
        self.rot = Rotation2::new(heading_rad);
        for (w, d) in self.dirs.iter_mut().zip(ray_dirs) {
            *w = self.rot * d;
        }
        map.cast_fan(origin, heading_rad, fan, &self.dirs, max_m, &mut self.hits);
    }
}

/// The flattened map.
#[derive(Clone, Debug)]
pub(crate) struct RadarMap {
    edges: Vec<Edge>,
    discs: Vec<Disc>,
    /// The primitives by cell, for single rays.
    grid: Grid,
}

/// Side of a [`Grid`] cell, m: a few primitives a cell in a furnished room (engineering
/// estimate; the cells grow so that a map has at most [`GRID_MAX_CELLS`] a side).
const GRID_CELL_M: f64 = 0.5;

/// Most cells along a side of a [`Grid`].
const GRID_MAX_CELLS: f64 = 256.0;

/// Most primitives a map may have for single rays to test every one instead of walking the
/// [`Grid`]. A scan costs about 35 instructions a primitive over some 220; a walk about 1000
/// whatever the map, its cells repeating the long walls (callgrind per ghost bounce, 0.5 m
/// cells: the corridor's 5 primitives 400 against 1070, the warehouse aisle's 12 590
/// against 1100, E1's 17 700 against 1020, E2's 42 1480 against 935). They break even
/// near 22.
const SCAN_MAX_PRIMITIVES: usize = 22;

/// Margin of the grid, m: a primitive is listed in every cell its box widened by this meets,
/// and a walk ends only this far past the nearest hit (far above the rounding of the cells'
/// boundaries and of the hits).
const GRID_MARGIN_M: f64 = 1e-6;

/// A uniform grid over the map's primitives (edges, then discs, numbered as in [`FanHit`]'s
/// `surface`): each cell lists those whose box meets it, so that a single ray tests only the
/// primitives of the cells it passes (Amanatides & Woo, "A fast voxel traversal algorithm
/// for ray tracing", Eurographics 1987).
#[derive(Clone, Debug)]
struct Grid {
    /// Corner of the first cell, m.
    min: Point2<f64>,
    cell_m: f64,
    /// Cells along x and y.
    nx: usize,
    ny: usize,
    /// Cell `i` lists `items[starts[i]..starts[i + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    /// The grid over primitives of boxes `boxes` (min, max corners, m).
    fn new(boxes: &[(Point2<f64>, Point2<f64>)]) -> Self {
        let margin = Vector2::new(GRID_MARGIN_M, GRID_MARGIN_M);
        let (lo, hi) = boxes.iter().fold(
            (
                Point2::new(f64::INFINITY, f64::INFINITY),
                Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
            ),
            |(lo, hi), (a, b)| (lo.inf(a), hi.sup(b)),
        );
        if boxes.is_empty() {
            return Self {
                min: Point2::origin(),
                cell_m: GRID_CELL_M,
                nx: 0,
                ny: 0,
                starts: vec![0],
                items: Vec::new(),
            };
        }
        let (lo, hi) = (lo - margin, hi + margin);
        let extent = hi - lo;
        let cell_m = GRID_CELL_M.max(extent.x.max(extent.y) / GRID_MAX_CELLS);
        let cells = |length: f64| (ceil(length / cell_m) as usize).max(1);
        let (nx, ny) = (cells(extent.x), cells(extent.y));
        let mut grid = Self {
            min: lo,
            cell_m,
            nx,
            ny,
            starts: Vec::new(),
            items: Vec::new(),
        };
        let mut lists = vec![Vec::new(); nx * ny];
        for ((a, b), k) in boxes.iter().zip(0u32..) {
            let ((x0, y0), (x1, y1)) = (grid.cell_of(a - margin), grid.cell_of(b + margin));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    lists[y * nx + x].push(k);
                }
            }
        }
        grid.starts.push(0);
        for list in lists {
            grid.items.extend(list);
            grid.starts.push(grid.items.len() as u32);
        }
        grid
    }

    /// The cell holding `p`, clamped into the grid.
    #[inline]
    fn cell_of(&self, p: Point2<f64>) -> (usize, usize) {
        let at = |v: f64, n: usize| ((v / self.cell_m).max(0.0) as usize).min(n - 1);
        (at(p.x - self.min.x, self.nx), at(p.y - self.min.y, self.ny))
    }

    /// Whether `p` lies in the grid.
    fn contains(&self, p: Point2<f64>) -> bool {
        let r = p - self.min;
        (0.0..self.nx as f64 * self.cell_m).contains(&r.x)
            && (0.0..self.ny as f64 * self.cell_m).contains(&r.y)
    }

    /// Walks the cells the unit ray `origin + t·dir` (origin in the grid) passes, in order,
    /// offering each cell's primitives to `test`, which returns the nearest hit so far, m,
    /// until a cell ends more than [`GRID_MARGIN_M`] beyond it or beyond `max_m`.
    fn walk(
        &self,
        origin: Point2<f64>,
        dir: Vector2<f64>,
        max_m: f64,
        mut test: impl FnMut(u32) -> f64,
    ) {
        let (mut x, mut y) = self.cell_of(origin);
        // Per axis: the step, the distance to the next boundary and between boundaries.
        let axis = |d: f64, o: f64, lo: f64, i: usize| {
            if d > 0.0 {
                (
                    1,
                    (lo + (i + 1) as f64 * self.cell_m - o) / d,
                    self.cell_m / d,
                )
            } else if d < 0.0 {
                (-1, (lo + i as f64 * self.cell_m - o) / d, -self.cell_m / d)
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (sx, mut tx, dx) = axis(dir.x, origin.x, self.min.x, x);
        let (sy, mut ty, dy) = axis(dir.y, origin.y, self.min.y, y);
        let mut nearest = f64::INFINITY;
        loop {
            let cell = y * self.nx + x;
            for &k in &self.items[self.starts[cell] as usize..self.starts[cell + 1] as usize] {
                nearest = test(k);
            }
            let exit = tx.min(ty);
            if exit > max_m || exit > nearest + GRID_MARGIN_M {
                return;
            }
            let step = |i: usize, s: isize, n: usize| i.checked_add_signed(s).filter(|&i| i < n);
            if tx < ty {
                let Some(i) = step(x, sx, self.nx) else {
                    return;
                };
                (x, tx) = (i, tx + dx);
            } else {
                let Some(i) = step(y, sy, self.ny) else {
                    return;
                };
                (y, ty) = (i, ty + dy);
            }
        }
    }
}

/// `x` rounded up, for |x| < 2⁶³ (see [`floor`]).
#[inline]
fn ceil(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t < x { t + 1.0 } else { t }
}

/// Wraps an angle to (−π, π].
#[inline]
pub(crate) fn wrap_angle(a: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    let w = a - TAU * floor((a + PI) / TAU);
    if w <= -PI { w + TAU } else { w }
}

/// atan2 within 2.1e-4 rad (polynomial of atan on [0, 1]); only used to find rays, 0.023 rad
/// apart: which rays of the fan a primitive covers (with a margin of [`RAY_MARGIN`]), and
/// which ray a point lies on for the map match's pairing.
#[inline]
pub(crate) fn fast_atan2(y: f64, x: f64) -> f64 {
    use core::f64::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (mn, mx) = if ax > ay { (ay, ax) } else { (ax, ay) };
    if mx == 0.0 {
        return 0.0;
    }
    let a = mn / mx;
    let s = a * a;
    let mut r = ((-0.046_496_474_9 * s + 0.159_314_22) * s - 0.327_622_764) * s * a + a;
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
}

/// Margin of [`Fan::rays_in`], in rays: [`fast_atan2`]'s 2.1e-4 rad is 0.01 of the default
/// 1.33° spacing, and 0.1 covers it up to 900 rays.
const RAY_MARGIN: f64 = 0.1;

/// Margin of the fan's outer-ray culling, m (far above the rounding of the signed distances).
const OUTSIDE_MARGIN_M: f64 = 1e-9;

/// The fan: `rays` directions from `-half_fov` to `+half_fov` (sensor frame), one step apart.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fan {
    pub half_fov_rad: f64,
    pub step_rad: f64,
    /// 1 / `step_rad`, rays per rad (a multiplication where a ray index is sought).
    pub rays_per_rad: f64,
    pub rays: usize,
}

impl Fan {
    /// `rays` (at least 2) over ±`half_fov_rad`.
    pub(crate) fn new(half_fov_rad: f64, rays: usize) -> Self {
        let step_rad = 2.0 * half_fov_rad / (rays - 1) as f64;
        Self {
            half_fov_rad,
            step_rad,
            rays_per_rad: 1.0 / step_rad,
            rays,
        }
    }

    /// The fractional ray index of `azimuth_rad` (sensor frame): 0 at −half_fov, `rays` − 1
    /// at +half_fov.
    #[inline]
    pub(crate) fn index(&self, azimuth_rad: f64) -> f64 {
        (azimuth_rad + self.half_fov_rad) * self.rays_per_rad
    }

    /// Azimuth of ray `j` in the sensor frame, rad.
    #[inline]
    pub(crate) fn azimuth(&self, j: usize) -> f64 {
        -self.half_fov_rad + self.step_rad * j as f64
    }

    /// Sensor-frame unit direction of every ray, in order.
    pub(crate) fn directions(&self) -> Vec<Vector2<f64>> {
        (0..self.rays)
            .map(|j| Vector2::new(self.azimuth(j).cos(), self.azimuth(j).sin()))
            .collect()
    }

    /// Rays whose azimuth may fall in the arc `[lo, hi]` (sensor frame, `lo` in (−π, π],
    /// `hi` ≥ `lo`, so the arc may reach past π), with [`RAY_MARGIN`] of margin. An arc of π or
    /// more gets every ray. A shorter one meets the fan (less than π wide) in one piece at
    /// most: either where it is or one turn back.
    #[inline]
    fn rays_in(&self, lo: f64, hi: f64) -> core::ops::Range<usize> {
        use core::f64::consts::{PI, TAU};
        if hi - lo >= PI {
            return 0..self.rays;
        }
        let here = self.rays_in_unwrapped(lo, hi);
        if here.is_empty() && hi > PI {
            self.rays_in_unwrapped(lo - TAU, hi - TAU)
        } else if here.is_empty() && lo < -PI {
            self.rays_in_unwrapped(lo + TAU, hi + TAU)
        } else {
            here
        }
    }

    /// Rays that may meet the circle of radius `radius_m` whose centre is at `rc` (relative
    /// to the sensor, world frame; `dist` = |rc| > `radius_m`) for a fan at `heading_rad`.
    #[inline]
    pub(crate) fn rays_about(
        &self,
        rc: Vector2<f64>,
        dist: f64,
        radius_m: f64,
        heading_rad: f64,
    ) -> core::ops::Range<usize> {
        let centre = wrap_angle(fast_atan2(rc.y, rc.x) - heading_rad);
        // tan of the half angle bounds it from above (asin x ≤ x/√(1 − x²)): a superset of
        // the rays, without a libm asin per circle.
        let half = radius_m / (dist * dist - radius_m * radius_m).sqrt();
        self.rays_in(centre - half, centre + half)
    }

    /// [`Fan::rays_in`] for an arc given in the fan's own angles, no wrap.
    #[inline]
    fn rays_in_unwrapped(&self, lo: f64, hi: f64) -> core::ops::Range<usize> {
        let first = ceil(self.index(lo) - RAY_MARGIN).max(0.0);
        let last = floor(self.index(hi) + RAY_MARGIN);
        if last < 0.0 || first >= self.rays as f64 {
            return 0..0;
        }
        // Both non-negative and far below 2³²: through u32, a cheaper conversion than to usize.
        first as u32 as usize..(last as u32 as usize + 1).min(self.rays)
    }
}

impl RadarMap {
    /// Flattens `scene`.
    pub(crate) fn new(scene: &Scene) -> Self {
        let mut edges: Vec<Edge> = scene
            .segments
            .iter()
            .map(|s| Edge::new(s.a, s.b, None, s.material))
            .collect();
        for p in &scene.polygons {
            let n = p.points.len();
            let orientation = signed_area(&p.points).signum();
            for i in 0..n {
                let (a, b) = (p.points[i], p.points[(i + 1) % n]);
                let e = b - a;
                let len = e.norm();
                if len > 0.0 {
                    // Counter-clockwise outline: outward normal (e.y, −e.x).
                    let outward = Vector2::new(e.y, -e.x) * (orientation / len);
                    edges.push(Edge::new(a, b, Some(outward), p.material));
                }
            }
        }
        let discs: Vec<Disc> = scene
            .circles
            .iter()
            .map(|c| Disc {
                center: c.center,
                radius_m: c.radius_m,
                material: c.material,
            })
            .collect();
        let boxes: Vec<(Point2<f64>, Point2<f64>)> = edges
            .iter()
            .map(|e| (e.a.inf(&e.b), e.a.sup(&e.b)))
            .chain(discs.iter().map(|d| {
                let r = Vector2::new(d.radius_m, d.radius_m);
                (d.center - r, d.center + r)
            }))
            .collect();
        Self {
            grid: Grid::new(&boxes),
            edges,
            discs,
        }
    }

    /// Casts the whole fan from `origin` at `heading_rad` into `hits` (one per ray, reset
    /// here); `dirs` are the rays' world-frame unit directions.
    pub(crate) fn cast_fan(
        &self,
        origin: Point2<f64>,
        heading_rad: f64,
        fan: &Fan,
        dirs: &[Vector2<f64>],
        max_m: f64,
        hits: &mut [FanHit],
    ) {
        hits.fill(FanHit::NONE);
        let (Some(&right), Some(&left)) = (dirs.first(), dirs.last()) else {
            return;
        };
        // Signed distances from the fan's outer rays' lines (positive: outside the fan,
        // which spans less than 180°); a primitive wholly outside one of them is skipped.
        let outside = |p: Vector2<f64>| cross(left, p).max(-cross(right, p));
        let max2 = max_m * max_m;
        let disc_ids = self.edges.len() as u32..;
        for (e, surface) in self.edges.iter().zip(0u32..) {
            let (ra, rb) = (e.a - origin, e.b - origin);
            let ab = rb - ra;
            if e.back_face(ra)
                || (cross(left, ra) > OUTSIDE_MARGIN_M && cross(left, rb) > OUTSIDE_MARGIN_M)
                || (cross(right, ra) < -OUTSIDE_MARGIN_M && cross(right, rb) < -OUTSIDE_MARGIN_M)
            {
                continue;
            }
            // Beyond range: only possible with an end beyond range (the closest point of a
            // segment with both ends in range is in range).
            if ra.norm_squared().max(rb.norm_squared()) > max2 {
                let t = (-ra.dot(&ab) / ab.norm_squared().max(1e-18)).clamp(0.0, 1.0);
                if (ra + ab * t).norm_squared() > max2 {
                    continue;
                }
            }
            let angle_a = fast_atan2(ra.y, ra.x);
            let aa = wrap_angle(angle_a - heading_rad);
            let delta = wrap_angle(fast_atan2(rb.y, rb.x) - angle_a);
            // The rays the edge may meet, and those strictly inside its angular span: more
            // than 0.9 of a ray from its ends' bearings (the margin and `fast_atan2`'s error
            // are 0.1 and 0.01 of a ray), which cross it between its ends.
            let (range, inside) = if delta.abs() > 0.9 * core::f64::consts::PI {
                (0..fan.rays, 0..0) // passes (almost) through the sensor: test every ray
            } else {
                let lo = if delta >= 0.0 { aa } else { aa + delta };
                let range = fan.rays_in(lo, lo + delta.abs());
                let inside = range.start + 1..range.end.saturating_sub(1);
                (range, inside)
            };
            let normal = facing_normal(ab, -ra);
            let t_num = cross(ra, ab);
            for j in range {
                let limit = hits[j].distance_m.min(max_m);
                let t = if inside.contains(&j) {
                    ray_segment_within(dirs[j], ab, t_num, limit)
                } else {
                    ray_segment_from(dirs[j], ra, ab, t_num, limit)
                };
                if let Some(t) = t {
                    hits[j] = FanHit {
                        distance_m: t,
                        normal,
                        material: e.material,
                        surface,
                    };
                }
            }
        }
        for (d, surface) in self.discs.iter().zip(disc_ids) {
            let rc = d.center - origin;
            let dist = rc.norm();
            if dist <= d.radius_m
                || dist - d.radius_m > max_m
                || outside(rc) > d.radius_m + OUTSIDE_MARGIN_M
            {
                continue;
            }
            for j in fan.rays_about(rc, dist, d.radius_m, heading_rad) {
                if let Some(t) = ray_circle(dirs[j], rc, d.radius_m, hits[j].distance_m.min(max_m))
                {
                    hits[j] = FanHit {
                        distance_m: t,
                        normal: (dirs[j] * t - rc) / d.radius_m,
                        material: d.material,
                        surface,
                    };
                }
            }
        }
    }

    /// The first surface along the unit ray `origin + t·dir`, `0 < t < max_m`, for an
    /// `origin` outside every closed outline (so back faces are skipped): the same hit,
    /// normal and material as [`crate::geometry::Geometry::ray_cast`] of the scene, with
    /// the normal facing the origin. The primitives are those of the grid's cells along the
    /// ray (all of them from an origin outside the grid, and in a map of at most
    /// [`SCAN_MAX_PRIMITIVES`]); the nearest hit wins, a tie the
    /// first primitive, as a scan over every primitive in order has it.
    pub(crate) fn ray_cast(
        &self,
        origin: Point2<f64>,
        dir: Vector2<f64>,
        max_m: f64,
    ) -> Option<FanHit> {
        let mut best: Option<(f64, u32)> = None;
        let primitives = self.edges.len() + self.discs.len();
        if primitives > SCAN_MAX_PRIMITIVES && self.grid.contains(origin) {
            self.grid.walk(origin, dir, max_m, |k| {
                self.offer(k, origin, dir, max_m, &mut best)
            });
        } else {
            for k in 0..primitives as u32 {
                self.offer(k, origin, dir, max_m, &mut best);
            }
        }
        best.map(|(t, k)| self.hit(k, origin, dir, t))
    }

    /// Tests primitive `k` against the ray for [`RadarMap::ray_cast`], keeping the nearest
    /// hit in `best` as (distance m, primitive); returns the nearest distance so far. A hit as
    /// near as the best so far still counts, and a tie goes to the first primitive.
    // Called from the walk and from the scan: with plain `#[inline]` it stays out of line
    // in one of them, and E1's run loop takes 218.7 M instructions against 216.4 M.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn offer(
        &self,
        k: u32,
        origin: Point2<f64>,
        dir: Vector2<f64>,
        max_m: f64,
        best: &mut Option<(f64, u32)>,
    ) -> f64 {
        let limit = best.map_or(max_m, |(t, _)| t.next_up().min(max_m));
        if let Some(t) = self.distance(k, origin, dir, limit)
            && best.is_none_or(|b| (t, k) < b)
        {
            *best = Some((t, k));
        }
        best.map_or(f64::INFINITY, |(t, _)| t)
    }

    /// The distance along the unit ray `origin + t·dir` to primitive `k` (edges, then
    /// discs), if it meets its front with `t < max_m`.
    #[inline]
    fn distance(&self, k: u32, origin: Point2<f64>, dir: Vector2<f64>, max_m: f64) -> Option<f64> {
        if let Some(e) = self.edges.get(k as usize) {
            let (ra, rb) = (e.a - origin, e.b - origin);
            if e.back_face(ra) {
                return None;
            }
            ray_segment(dir, ra, rb, max_m)
        } else {
            let d = &self.discs[k as usize - self.edges.len()];
            ray_circle(dir, d.center - origin, d.radius_m, max_m)
        }
    }

    /// The hit at distance `t_m` on primitive `k` along the unit ray `origin + t·dir`.
    fn hit(&self, k: u32, origin: Point2<f64>, dir: Vector2<f64>, t_m: f64) -> FanHit {
        let (normal, material) = if let Some(e) = self.edges.get(k as usize) {
            let (ra, rb) = (e.a - origin, e.b - origin);
            (facing_normal(rb - ra, -ra), e.material)
        } else {
            let d = &self.discs[k as usize - self.edges.len()];
            ((dir * t_m - (d.center - origin)) / d.radius_m, d.material)
        };
        FanHit {
            distance_m: t_m,
            normal,
            material,
            surface: k,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Circle, Geometry, Polygon, Segment};

    fn scene() -> Scene {
        let w = |a: (f64, f64), b: (f64, f64)| Segment {
            a: Point2::new(a.0, a.1),
            b: Point2::new(b.0, b.1),
            material: Material::Concrete,
        };
        Scene {
            segments: vec![
                w((0.0, 0.0), (8.0, 0.0)),
                w((8.0, 0.0), (8.0, 6.0)),
                w((8.0, 6.0), (0.0, 6.0)),
                w((0.0, 6.0), (0.0, 0.0)),
            ],
            polygons: vec![Polygon {
                points: vec![
                    Point2::new(4.0, 2.0),
                    Point2::new(5.0, 2.0),
                    Point2::new(5.0, 2.6),
                    Point2::new(4.0, 2.6),
                ],
                material: Material::Wood,
            }],
            circles: vec![Circle {
                center: Point2::new(5.5, 4.0),
                radius_m: 0.3,
                material: Material::Plant,
            }],
        }
    }

    #[test]
    fn fan_matches_scene_ray_cast() {
        // Second method: the generic per-ray cast of `Scene` must agree with the fan: at a few
        // fixed poses, and at random poses where one ray passes a vertex of the block within
        // micrometres (culling by angle has no slack there). Random poses also put walls
        // behind the sensor that sweep into the fan past ±π, which the culling once missed.
        use rand::RngExt;
        let s = scene();
        let map = RadarMap::new(&s);
        let fan = Fan::new(60f64.to_radians(), 121);
        let vertices: Vec<Point2<f64>> = s.polygons[0].points.clone();
        let mut rng = crate::rng::stream(7, "fan poses");
        let mut poses = vec![
            ((1.0, 1.0), 0.3),
            ((6.5, 3.0), 2.5),
            ((3.0, 5.0), -1.2),
            ((7.5, 0.5), 3.1),
        ];
        while poses.len() < 400 {
            let o = Point2::new(rng.random_range(0.2..7.8), rng.random_range(0.2..5.8));
            let inside_block = (3.9..5.1).contains(&o.x) && (1.9..2.7).contains(&o.y);
            if inside_block || (o - Point2::new(5.5, 4.0)).norm() < 0.4 {
                continue;
            }
            let to = vertices[rng.random_range(0..vertices.len())] - o;
            // Some ray, not only the middle one, passes within micrometres of the vertex, on
            // either side (exactly through it, touching the corner is a matter of rounding).
            let ray = rng.random_range(0..fan.rays);
            let miss = rng.random_range(1e-7..2e-6) * if rng.random() { 1.0 } else { -1.0 };
            poses.push(((o.x, o.y), to.y.atan2(to.x) - fan.azimuth(ray) + miss));
        }
        for (o, heading) in poses {
            let o = Point2::new(o.0, o.1);
            let dirs: Vec<_> = (0..fan.rays)
                .map(|j| {
                    let a = heading + fan.azimuth(j);
                    Vector2::new(a.cos(), a.sin())
                })
                .collect();
            let mut hits = vec![FanHit::NONE; fan.rays];
            map.cast_fan(o, heading, &fan, &dirs, 10.0, &mut hits);
            for (j, h) in hits.iter().enumerate() {
                let reference = s.ray_cast(o, dirs[j], 10.0);
                match reference {
                    Some(r) => {
                        assert!(
                            (r.distance_m - h.distance_m).abs() < 1e-9,
                            "ray {j} from {o} at {heading}: {r:?} vs {}",
                            h.distance_m
                        );
                        assert_eq!(r.material, h.material);
                        assert!((r.normal - h.normal).norm() < 1e-9);
                    }
                    None => assert!(h.distance_m.is_infinite()),
                }
            }
        }
    }

    #[test]
    fn single_rays_through_the_grid_match_the_scene_s_ray_cast() {
        // Second method: the generic cast over every primitive. Random rays from inside the
        // room, from points on its surfaces (as the ghosts' bounces start), along the grid's
        // lines and from outside the grid (every primitive tested), over a room with more
        // primitives than one cell holds and a wall across many cells.
        use rand::RngExt;
        // Two walls across the room, in most cells, and posts on a lattice between: a walk
        // that ended at the first cell with a hit would return a wall behind a post.
        let mut s = scene();
        for (a, b) in [((0.5, 5.5), (7.5, 0.7)), ((0.3, 0.4), (7.6, 5.2))] {
            s.segments.push(Segment {
                a: Point2::new(a.0, a.1),
                b: Point2::new(b.0, b.1),
                material: Material::Glass,
            });
        }
        for i in 0..8 {
            for j in 0..6 {
                s.circles.push(Circle {
                    center: Point2::new(0.45 + f64::from(i), 0.55 + f64::from(j)),
                    radius_m: 0.08,
                    material: Material::Metal,
                });
            }
        }
        let map = RadarMap::new(&s);
        // Enough primitives that rays from inside walk the grid rather than scan.
        assert!(map.edges.len() + map.discs.len() > SCAN_MAX_PRIMITIVES);
        assert!(
            map.grid.nx * map.grid.ny > 100,
            "{} x {}",
            map.grid.nx,
            map.grid.ny
        );
        let mut rng = crate::rng::stream(9, "grid rays");
        let (mut hits, mut outside) = (0, 0);
        for k in 0..4000 {
            let a: f64 = rng.random_range(-3.2..3.2);
            let dir = Vector2::new(a.cos(), a.sin());
            let origin = match k % 4 {
                0 => Point2::new(rng.random_range(0.1..7.9), rng.random_range(0.1..5.9)),
                // Just off a surface, as a ghost's bounce starts.
                1 => {
                    let o = Point2::new(rng.random_range(0.5..7.5), rng.random_range(0.5..5.5));
                    let Some(h) = s.ray_cast(o, dir, 20.0) else {
                        continue;
                    };
                    o + dir * h.distance_m + h.normal * 1e-6
                }
                // On a line between cells (x = 3.0 m from the grid's corner is one).
                2 => Point2::new(
                    map.grid.min.x + 6.0 * map.grid.cell_m,
                    rng.random_range(0.1..5.9),
                ),
                _ => Point2::new(rng.random_range(-3.0..-1.0), rng.random_range(-1.0..7.0)),
            };
            let inside_block = (4.0..5.0).contains(&origin.x) && (2.0..2.6).contains(&origin.y);
            let in_disc = s
                .circles
                .iter()
                .any(|c| (origin - c.center).norm() <= c.radius_m);
            if inside_block || in_disc {
                continue;
            }
            outside += usize::from(!map.grid.contains(origin));
            let max_m = rng.random_range(0.5..12.0);
            let got = map.ray_cast(origin, dir, max_m);
            match s.ray_cast(origin, dir, max_m) {
                Some(r) => {
                    let h = got.unwrap_or_else(|| panic!("{origin} {dir}: nothing, not {r:?}"));
                    assert!((r.distance_m - h.distance_m).abs() < 1e-9, "{origin} {dir}");
                    assert_eq!(r.material, h.material);
                    assert!((r.normal - h.normal).norm() < 1e-9);
                    hits += 1;
                }
                None => assert!(got.is_none(), "{origin} {dir}: {got:?}"),
            }
        }
        assert!(
            hits > 2500 && outside > 500,
            "{hits} hits, {outside} from outside"
        );
    }

    #[test]
    fn fast_atan2_is_accurate() {
        for i in 0..1000 {
            let a = -3.1 + 0.0062 * f64::from(i);
            let (y, x) = (a.sin() * 2.0, a.cos() * 2.0);
            assert!((fast_atan2(y, x) - y.atan2(x)).abs() < 2.5e-4);
        }
    }
}
