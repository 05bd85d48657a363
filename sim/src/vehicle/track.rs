//! Tracks the vehicle follows: a straight line, an oval race track or a polyline with rounded
//! corners, as a chain of line and arc pieces parametrised by arc length.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::{Point2, Vector2};

use crate::angle::rem_euclid;

/// Largest spacing of [`Track::polyline`] points on arcs, m.
const POLYLINE_ARC_SPACING_M: f64 = 0.05;
/// A `Path` corner turning by more than 90° whose fillet the clamp would shrink below this
/// share of the corner radius is driven as a keyhole turn instead (see [`Track::Path`]):
/// half of the default 0.5 m is 0.25 m, about the tightest arc the wheels hold at 4 km/h
/// (outer wheel at v·(1 + 0.105 m/0.25 m) = 1.58 m/s against the 1.70 m/s no-load speed).
const KEYHOLE_BELOW_SHARE: f64 = 0.5;
/// `Path` pieces shorter than this are left out (a segment used up by its corners' tangent
/// points, a corner without a turn), m.
const MIN_PIECE_M: f64 = 1e-9;

/// A validated track (docs/formats.md "Scenario file", `track`).
#[derive(Clone, Debug, PartialEq)]
pub enum Track {
    /// A straight line from `from` to `to`, m.
    Straight {
        /// Start, m.
        from: Point2<f64>,
        /// End, m.
        to: Point2<f64>,
    },
    /// An oval: two straights parallel to x joined by two half circles, driven
    /// counter-clockwise from the left end of the lower straight.
    Race {
        /// Centre of the oval, m.
        center: Point2<f64>,
        /// Length of each straight, m.
        straight_m: f64,
        /// Radius of the half circles, m.
        radius_m: f64,
    },
    /// A polyline through `points`; `closed` joins the last point to the first. Each corner
    /// is driven as a fillet: a circular arc of radius `corner_radius_m` tangent to both
    /// segments, its tangent points r·tan(|θ|/2) from the vertex for a turn θ (0.5 m at 90°,
    /// 1.21 m at 135°, 5.7 m at 170° with r = 0.5 m).
    ///
    /// Where a segment is too short to hold the tangent points of both its corners, both
    /// corners' fillets shrink by the same factor, L / (t₁ + t₂) for a segment of length L
    /// whose corners need t₁ and t₂ at the full radius; a corner takes the smaller factor of
    /// its two segments, so its radius is r times that factor (an open path's first and last
    /// points are no corners and need nothing).
    ///
    /// A corner turning by more than 90° whose clamped radius would fall below half of
    /// `corner_radius_m` (among them every reversal, 180°, where no fillet exists) is driven
    /// as a keyhole instead, at the full radius: from the vertex an arc of r turning away from
    /// the turn, a loop of r around a centre beyond the vertex on the bisector, and an arc of
    /// r turning away again, back through the vertex onto the next segment. For a reversal
    /// the loop's centre is √3·r beyond the vertex: the keyhole reaches (1 + √3)·r ≈ 2.73·r
    /// past it and r to either side, and is (7π/3)·r long. An exact reversal loops to the left.
    Path {
        /// Vertices, m.
        points: Vec<Point2<f64>>,
        /// Whether the path is a loop.
        closed: bool,
        /// Radius of the corner arcs, m, > 0.
        corner_radius_m: f64,
    },
}

/// One piece of a track.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// Straight from `a` to `b`.
    Line {
        /// Start, m.
        a: Point2<f64>,
        /// End, m.
        b: Point2<f64>,
    },
    /// Arc around `center` from polar angle `start_rad` over `sweep_rad`: counter-clockwise
    /// (a left turn) for `sweep_rad` > 0, clockwise (a right turn) for `sweep_rad` < 0.
    Arc {
        /// Centre, m.
        center: Point2<f64>,
        /// Radius, m.
        radius_m: f64,
        /// Polar angle of the start point about the centre, rad.
        start_rad: f64,
        /// Angle swept, rad: positive counter-clockwise, negative clockwise.
        sweep_rad: f64,
    },
}

/// The nearest track point to a position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Arc length of the nearest point from the track start, m (within one lap).
    pub s_m: f64,
    /// Signed distance from the track, m, positive when the position is left of it.
    pub lateral_m: f64,
    /// Track heading at the nearest point, rad.
    pub heading_rad: f64,
}

impl Piece {
    /// Length, m.
    pub fn length_m(&self) -> f64 {
        match *self {
            Piece::Line { a, b } => (b - a).norm(),
            Piece::Arc {
                radius_m,
                sweep_rad,
                ..
            } => radius_m * sweep_rad.abs(),
        }
    }

    /// Point, heading (rad) and curvature (1/m, positive turning left) at arc length `s`
    /// from the piece's start (clamped to the piece).
    pub fn at(&self, s: f64) -> (Point2<f64>, f64, f64) {
        let s = s.clamp(0.0, self.length_m());
        match *self {
            Piece::Line { a, b } => {
                let d = b - a;
                let u = d / d.norm().max(f64::MIN_POSITIVE);
                (a + u * s, d.y.atan2(d.x), 0.0)
            }
            Piece::Arc {
                center,
                radius_m,
                start_rad,
                sweep_rad,
            } => {
                // dir = 1 leaves every expression as it was for counter-clockwise arcs.
                let dir = arc_direction(sweep_rad);
                let phi = start_rad + dir * (s / radius_m);
                (
                    center + Vector2::new(phi.cos(), phi.sin()) * radius_m,
                    phi + dir * (PI / 2.0),
                    dir / radius_m,
                )
            }
        }
    }

    /// Curvature, 1/m, positive turning left.
    pub fn curvature(&self) -> f64 {
        match *self {
            Piece::Line { .. } => 0.0,
            Piece::Arc {
                radius_m,
                sweep_rad,
                ..
            } => arc_direction(sweep_rad) / radius_m,
        }
    }

    /// Nearest point of the piece to `p`: (arc length from the piece start, distance, lateral
    /// offset positive to the left, heading).
    fn project(&self, p: Point2<f64>) -> (f64, f64, f64, f64) {
        match *self {
            Piece::Line { a, b } => {
                let d = b - a;
                let len = d.norm().max(f64::MIN_POSITIVE);
                let u = d / len;
                let t = (p - a).dot(&u).clamp(0.0, len);
                let q = a + u * t;
                (t, (p - q).norm(), u.perp(&(p - a)), d.y.atan2(d.x))
            }
            Piece::Arc {
                center,
                radius_m,
                start_rad,
                sweep_rad,
            } => {
                // Angles measured in the arc's own sense (dir = 1: as before, counter-clockwise).
                let dir = arc_direction(sweep_rad);
                let sweep = sweep_rad.abs();
                let r = p - center;
                let delta = rem_euclid(dir * (r.y.atan2(r.x) - start_rad), TAU);
                // Beyond the end: snap to whichever end is angularly closer.
                let delta = if delta <= sweep {
                    delta
                } else if delta - sweep < TAU - delta {
                    sweep
                } else {
                    0.0
                };
                let phi = start_rad + dir * delta;
                let q = center + Vector2::new(phi.cos(), phi.sin()) * radius_m;
                // Left of a counter-clockwise arc is inside it, left of a clockwise one outside.
                (
                    delta * radius_m,
                    (p - q).norm(),
                    dir * (radius_m - r.norm()),
                    phi + dir * (PI / 2.0),
                )
            }
        }
    }
}

/// 1 for a counter-clockwise arc (`sweep_rad` ≥ 0), −1 for a clockwise one.
fn arc_direction(sweep_rad: f64) -> f64 {
    if sweep_rad < 0.0 { -1.0 } else { 1.0 }
}

impl Piece {
    /// Points whose convex hull holds the piece: a line's ends; an arc's ends and those of
    /// its circle's four axis points (rightmost, topmost, leftmost, lowest) that lie on it.
    pub fn extreme_points(&self) -> Vec<Point2<f64>> {
        match *self {
            Piece::Line { a, b } => vec![a, b],
            Piece::Arc {
                center,
                radius_m,
                start_rad,
                sweep_rad,
            } => {
                let len = self.length_m();
                let dir = arc_direction(sweep_rad);
                let mut out = vec![self.at(0.0).0, self.at(len).0];
                for k in 0..4 {
                    let axis = f64::from(k) * FRAC_PI_2;
                    if (dir * (axis - start_rad)).rem_euclid(TAU) <= sweep_rad.abs() {
                        out.push(center + Vector2::new(axis.cos(), axis.sin()) * radius_m);
                    }
                }
                out
            }
        }
    }
}

impl Track {
    /// `straight`, `race` or `path`.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Track::Straight { .. } => "straight",
            Track::Race { .. } => "race",
            Track::Path { .. } => "path",
        }
    }

    /// Whether the track is a loop (laps repeat it).
    pub fn is_closed(&self) -> bool {
        match self {
            Track::Straight { .. } => false,
            Track::Race { .. } => true,
            Track::Path { closed, .. } => *closed,
        }
    }

    /// The pieces in driving order.
    pub fn pieces(&self) -> Vec<Piece> {
        match self {
            Track::Straight { from, to } => vec![Piece::Line { a: *from, b: *to }],
            Track::Race {
                center,
                straight_m,
                radius_m,
            } => {
                let (hs, r) = (straight_m / 2.0, *radius_m);
                let c = *center;
                let right = c + Vector2::new(hs, 0.0);
                let left = c - Vector2::new(hs, 0.0);
                vec![
                    Piece::Line {
                        a: left - Vector2::new(0.0, r),
                        b: right - Vector2::new(0.0, r),
                    },
                    Piece::Arc {
                        center: right,
                        radius_m: r,
                        start_rad: -PI / 2.0,
                        sweep_rad: PI,
                    },
                    Piece::Line {
                        a: right + Vector2::new(0.0, r),
                        b: left + Vector2::new(0.0, r),
                    },
                    Piece::Arc {
                        center: left,
                        radius_m: r,
                        start_rad: PI / 2.0,
                        sweep_rad: PI,
                    },
                ]
            }
            Track::Path {
                points,
                closed,
                corner_radius_m,
            } => path_pieces(points, *closed, *corner_radius_m),
        }
    }

    /// Length of one lap, m.
    pub fn length_m(&self) -> f64 {
        self.pieces().iter().map(Piece::length_m).sum()
    }

    /// Start position and heading (rad).
    pub fn start_pose(&self) -> (Point2<f64>, f64) {
        let pieces = self.pieces();
        pieces.first().map_or((Point2::origin(), 0.0), |p| {
            let (q, heading, _) = p.at(0.0);
            (q, heading)
        })
    }

    /// Points along one lap for display: piece ends, and at most 5 cm apart on arcs.
    pub fn polyline(&self) -> Vec<Point2<f64>> {
        let pieces = self.pieces();
        let mut out = Vec::new();
        if let Some(first) = pieces.first() {
            out.push(first.at(0.0).0);
        }
        for p in &pieces {
            let n = match p {
                Piece::Line { .. } => 1,
                Piece::Arc { .. } => {
                    (p.length_m() / POLYLINE_ARC_SPACING_M).ceil().max(1.0) as usize
                }
            };
            let len = p.length_m();
            out.extend((1..=n).map(|i| p.at(len * i as f64 / n as f64).0));
        }
        out
    }
}

/// How one vertex of a `Path` is driven.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Corner {
    /// Not a corner: an open path's end, or no turn.
    Through,
    /// A fillet turning by `turn_rad` (left positive) with tangent points `tangent_m` from
    /// the vertex, m.
    Fillet { turn_rad: f64, tangent_m: f64 },
    /// A keyhole turning by `turn_rad` (left positive) at the full corner radius.
    Keyhole { turn_rad: f64 },
}

/// Turn from direction `a` to direction `b`, rad, in (−π, π]; left positive. A reversal
/// (antiparallel within rounding) is +π, so it loops to the left whatever the rounding.
fn turn_rad(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let (cross, dot) = (a.perp(&b), a.dot(&b));
    if dot < 0.0 && cross.abs() <= 1e-12 * dot.abs() {
        PI
    } else {
        cross.atan2(dot)
    }
}

/// Pieces of a polyline through `points` (a loop if `closed`) with its corners rounded to
/// `radius_m` (docs on [`Track::Path`]): lines between the tangent points, fillet arcs, and
/// keyholes where a fillet would be too tight. Repeated points count once.
fn path_pieces(points: &[Point2<f64>], closed: bool, radius_m: f64) -> Vec<Piece> {
    let mut pts: Vec<Point2<f64>> = Vec::with_capacity(points.len());
    for &p in points {
        if pts.last().is_none_or(|q| (p - q).norm() > MIN_PIECE_M) {
            pts.push(p);
        }
    }
    if closed
        && pts.len() > 2
        && pts
            .first()
            .is_some_and(|f| (pts[pts.len() - 1] - f).norm() <= MIN_PIECE_M)
    {
        pts.pop();
    }
    let n = pts.len();
    if n < 2 {
        return points
            .first()
            .map(|&a| vec![Piece::Line { a, b: a }])
            .unwrap_or_default();
    }
    // Segment j runs from vertex j to vertex j + 1 (mod n on a loop).
    let segments = if closed { n } else { n - 1 };
    let seg = |j: usize| (pts[j % n], pts[(j + 1) % n]);
    let length = |j: usize| {
        let (a, b) = seg(j);
        (b - a).norm()
    };
    let unit = |j: usize| {
        let (a, b) = seg(j);
        (b - a) / (b - a).norm()
    };
    // The segments into and out of vertex i, if it has both.
    let sides = |i: usize| -> Option<(usize, usize)> {
        if closed {
            Some(((i + n - 1) % n, i))
        } else if i == 0 || i == n - 1 {
            None
        } else {
            Some((i - 1, i))
        }
    };
    let turns: Vec<f64> = (0..n)
        .map(|i| sides(i).map_or(0.0, |(a, b)| turn_rad(unit(a), unit(b))))
        .collect();
    // Tangent length of each corner's fillet at the full radius, m.
    let full_m: Vec<f64> = turns
        .iter()
        .map(|t| radius_m * (t.abs() / 2.0).tan())
        .collect();
    // The clamp: each corner's share of its tangent lengths that fit, given which corners
    // are keyholes (they need none).
    let factors = |keyhole: &[bool]| -> Vec<f64> {
        let need = |i: usize| if keyhole[i] { 0.0 } else { full_m[i] };
        let fits = |j: usize| {
            let demand = need(j % n) + need((j + 1) % n);
            if demand > length(j) {
                length(j) / demand
            } else {
                1.0
            }
        };
        (0..n)
            .map(|i| sides(i).map_or(1.0, |(a, b)| fits(a).min(fits(b))))
            .collect()
    };
    let first = factors(&vec![false; n]);
    let keyhole: Vec<bool> = turns
        .iter()
        .zip(&first)
        .map(|(t, f)| t.abs() > FRAC_PI_2 && *f < KEYHOLE_BELOW_SHARE)
        .collect();
    // Keyholes free their segments: the other corners' factors can only grow, so none of
    // them falls below the keyhole share it passed with.
    let factor = factors(&keyhole);
    let corners: Vec<Corner> = (0..n)
        .map(|i| {
            if sides(i).is_none() || turns[i] == 0.0 {
                Corner::Through
            } else if keyhole[i] {
                Corner::Keyhole { turn_rad: turns[i] }
            } else {
                Corner::Fillet {
                    turn_rad: turns[i],
                    tangent_m: full_m[i] * factor[i],
                }
            }
        })
        .collect();
    let tangent = |i: usize| match corners[i] {
        Corner::Fillet { tangent_m, .. } => tangent_m,
        Corner::Through | Corner::Keyhole { .. } => 0.0,
    };
    let mut pieces = Vec::new();
    let mut push = |piece: Piece| {
        if piece.length_m() > MIN_PIECE_M {
            pieces.push(piece);
        }
    };
    for j in 0..segments {
        let (a, b) = seg(j);
        let u = unit(j);
        let end = (j + 1) % n;
        push(Piece::Line {
            a: a + u * tangent(j % n),
            b: b - u * tangent(end),
        });
        match corners[end] {
            Corner::Through => {}
            Corner::Fillet {
                turn_rad,
                tangent_m,
            } => push(fillet(b, u, turn_rad, tangent_m)),
            Corner::Keyhole { turn_rad } => {
                for piece in keyhole_arcs(b, u, turn_rad, radius_m) {
                    push(piece);
                }
            }
        }
    }
    pieces
}

/// The arc at vertex `b`, entered along unit direction `u`, turning by `turn_rad` ≠ 0 (left
/// positive) with its tangent points `tangent_m` from the vertex: radius
/// `tangent_m`/tan(|turn|/2), centre on the turn's side of the incoming segment.
fn fillet(b: Point2<f64>, u: Vector2<f64>, turn_rad: f64, tangent_m: f64) -> Piece {
    let radius_m = tangent_m / (turn_rad.abs() / 2.0).tan();
    let side = Vector2::new(-u.y, u.x) * turn_rad.signum();
    let entry = b - u * tangent_m;
    let center = entry + side * radius_m;
    Piece::Arc {
        center,
        radius_m,
        start_rad: (-side.y).atan2(-side.x),
        sweep_rad: turn_rad,
    }
}

/// The three arcs of radius `radius_m` of a keyhole at vertex `b`, entered along unit
/// direction `u`, turning by `turn_rad` (left positive, |turn| > 90°): away from the turn
/// to a loop centred on the outer bisector, around it, and away again back to the vertex.
fn keyhole_arcs(b: Point2<f64>, u: Vector2<f64>, turn_rad: f64, radius_m: f64) -> [Piece; 3] {
    let sigma = turn_rad.signum();
    let (c, s) = (turn_rad.cos(), turn_rad.sin());
    let out = Vector2::new(c * u.x - s * u.y, s * u.x + c * u.y);
    // Away from the turn: right of the direction for a left turn.
    let away = |d: Vector2<f64>| Vector2::new(d.y, -d.x) * sigma;
    let entry = b + away(u) * radius_m;
    let exit = b + away(out) * radius_m;
    // The loop's centre on the bisector pointing out of the corner, 2r from both small
    // centres: with ε = π − |turn|, at r·(sin(ε/2) + √(4 − cos²(ε/2))) from the vertex.
    let half = (PI - turn_rad.abs()) / 2.0;
    let along = radius_m * (half.sin() + (4.0 - half.cos().powi(2)).sqrt());
    let loop_center = b + (u - out).normalize() * along;
    let angle = |v: Vector2<f64>| v.y.atan2(v.x);
    // Sweep from polar angle `from` to `to` in sense `dir` (1 counter-clockwise).
    let sweep = |from: f64, to: f64, dir: f64| dir * (dir * (to - from)).rem_euclid(TAU);
    let arc = |center: Point2<f64>, from: f64, to: f64, dir: f64| Piece::Arc {
        center,
        radius_m,
        start_rad: from,
        sweep_rad: sweep(from, to, dir),
    };
    [
        arc(entry, angle(b - entry), angle(loop_center - entry), -sigma),
        arc(
            loop_center,
            angle(entry - loop_center),
            angle(exit - loop_center),
            sigma,
        ),
        arc(exit, angle(loop_center - exit), angle(b - exit), -sigma),
    ]
}

/// A track prepared for fast queries: its pieces and their start arc lengths.
#[derive(Clone, Debug)]
pub struct TrackGeometry {
    pieces: Vec<Piece>,
    starts_m: Vec<f64>,
    length_m: f64,
    closed: bool,
}

impl TrackGeometry {
    /// Prepares `track`.
    pub fn new(track: &Track) -> Self {
        let pieces = track.pieces();
        let mut starts_m = Vec::with_capacity(pieces.len());
        let mut s = 0.0;
        for p in &pieces {
            starts_m.push(s);
            s += p.length_m();
        }
        Self {
            pieces,
            starts_m,
            length_m: s,
            closed: track.is_closed(),
        }
    }

    /// Length of one lap, m.
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// Whether the track is a loop.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Arc length within one lap, m, after `progress_m` of driving over all laps: wrapped
    /// on loops; on open tracks (one lap) `progress_m` itself, so that the end of the track
    /// stays the end and does not wrap to its start.
    pub fn lap_position_m(&self, progress_m: f64) -> f64 {
        if self.closed {
            rem_euclid(progress_m, self.length_m.max(f64::MIN_POSITIVE))
        } else {
            progress_m
        }
    }

    /// Index of the piece holding arc length `s` (wrapped for loops, clamped for open
    /// tracks), m, and `s` measured from that piece's start.
    fn locate(&self, s: f64) -> (usize, f64) {
        let s = if self.closed {
            rem_euclid(s, self.length_m)
        } else {
            s.clamp(0.0, self.length_m)
        };
        let i = self
            .starts_m
            .partition_point(|&start| start <= s)
            .saturating_sub(1);
        (i, s - self.starts_m.get(i).copied().unwrap_or(0.0))
    }

    /// Point, heading (rad) and curvature (1/m) at arc length `s` (wrapped for loops,
    /// clamped for open tracks), m.
    pub fn at(&self, s: f64) -> (Point2<f64>, f64, f64) {
        let (i, local) = self.locate(s);
        self.pieces
            .get(i)
            .map_or((Point2::origin(), 0.0, 0.0), |p| p.at(local))
    }

    /// Curvature at arc length `s`, 1/m (at a boundary between pieces: the later piece's).
    pub fn curvature(&self, s: f64) -> f64 {
        self.pieces
            .get(self.locate(s).0)
            .map_or(0.0, Piece::curvature)
    }

    /// The track point nearest to `p` among those within `window_m` of arc length `hint_m`
    /// (loops: measured around the loop), or the nearest overall if none is.
    pub fn project(&self, p: Point2<f64>, hint_m: f64, window_m: f64) -> Projection {
        let mut best: Option<(f64, Projection)> = None;
        let mut best_any: Option<(f64, Projection)> = None;
        for (piece, start) in self.pieces.iter().zip(&self.starts_m) {
            let (s_local, dist, lateral_m, heading_rad) = piece.project(p);
            let proj = Projection {
                s_m: start + s_local,
                lateral_m,
                heading_rad,
            };
            if best_any.is_none_or(|(d, _)| dist < d) {
                best_any = Some((dist, proj));
            }
            if self.arc_distance(proj.s_m, hint_m).abs() <= window_m
                && best.is_none_or(|(d, _)| dist < d)
            {
                best = Some((dist, proj));
            }
        }
        best.or(best_any).map_or(
            Projection {
                s_m: 0.0,
                lateral_m: 0.0,
                heading_rad: 0.0,
            },
            |(_, proj)| proj,
        )
    }

    /// `to − from` in arc length, m; on loops the shorter way round (in (−L/2, L/2]).
    pub fn arc_distance(&self, to_m: f64, from_m: f64) -> f64 {
        let d = to_m - from_m;
        if self.closed {
            let l = self.length_m;
            let w = rem_euclid(d + l / 2.0, l) - l / 2.0;
            if w <= -l / 2.0 { w + l } else { w }
        } else {
            d
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oval() -> Track {
        Track::Race {
            center: Point2::new(6.0, 4.0),
            straight_m: 3.0,
            radius_m: 1.2,
        }
    }

    #[test]
    fn race_lap_is_two_straights_and_a_circle() {
        assert!((oval().length_m() - (6.0 + TAU * 1.2)).abs() < 1e-12);
        assert_eq!(oval().start_pose(), (Point2::new(4.5, 2.8), 0.0));
    }

    #[test]
    fn polyline_points_are_at_most_5_cm_apart_on_arcs_and_on_the_track() {
        let pts = oval().polyline();
        let g = TrackGeometry::new(&oval());
        for w in pts.windows(2) {
            let d = (w[1] - w[0]).norm();
            // Straights are one segment of 3 m; everything else is an arc chord.
            assert!(d <= 0.05 + 1e-9 || (d - 3.0).abs() < 1e-9, "spacing {d}");
        }
        for p in &pts {
            let proj = g.project(*p, 0.0, f64::INFINITY);
            assert!(
                proj.lateral_m.abs() < 1e-9,
                "{p} off the track by {}",
                proj.lateral_m
            );
        }
    }

    #[test]
    fn projection_is_positive_left_of_the_track() {
        let g = TrackGeometry::new(&oval());
        // Inside the oval is left of a counter-clockwise lap: above the lower straight,
        // and inside the right bend.
        let lower = g.project(Point2::new(6.0, 2.9), 1.5, 0.5);
        assert!((lower.lateral_m - 0.1).abs() < 1e-12 && (lower.s_m - 1.5).abs() < 1e-12);
        let bend = g.project(Point2::new(7.5 + 1.0, 4.0), 3.0 + 0.6 * PI, 0.5);
        assert!((bend.lateral_m - 0.2).abs() < 1e-12);
        assert!((bend.s_m - (3.0 + 0.6 * PI)).abs() < 1e-9);
        assert!((bend.heading_rad - PI / 2.0).abs() < 1e-12);
    }

    fn path(points: &[(f64, f64)], closed: bool, r: f64) -> Track {
        Track::Path {
            points: points.iter().map(|&(x, y)| Point2::new(x, y)).collect(),
            closed,
            corner_radius_m: r,
        }
    }

    /// Largest gap in position, m, and in heading, rad, between one piece's end and the
    /// next one's start (on a loop also the last piece's end and the first one's start).
    fn joins(track: &Track) -> (f64, f64) {
        let pieces = track.pieces();
        let mut pairs: Vec<(Piece, Piece)> = pieces.windows(2).map(|w| (w[0], w[1])).collect();
        if track.is_closed() {
            pairs.push((pieces[pieces.len() - 1], pieces[0]));
        }
        pairs.iter().fold((0.0f64, 0.0f64), |(dp, dh), (a, b)| {
            let (p, h, _) = a.at(a.length_m());
            let (q, g, _) = b.at(0.0);
            let dh_ab = ((g - h + PI).rem_euclid(TAU) - PI).abs();
            (dp.max((q - p).norm()), dh.max(dh_ab))
        })
    }

    #[test]
    fn a_90_degree_corner_is_a_quarter_circle_tangent_r_from_the_corner() {
        // Closed form: the tangent points lie r from the corner along each segment, the
        // centre at (8 − r, 4 + r), and the arc of r·π/2 replaces 2r of the polyline.
        let r = 0.5;
        let t = path(&[(1.5, 4.0), (8.0, 4.0), (8.0, 5.5)], false, r);
        let pieces = t.pieces();
        assert_eq!(pieces.len(), 3, "{pieces:?}");
        assert_eq!(
            pieces[0],
            Piece::Line {
                a: Point2::new(1.5, 4.0),
                b: Point2::new(8.0 - r, 4.0)
            }
        );
        let Piece::Arc {
            center,
            radius_m,
            sweep_rad,
            ..
        } = pieces[1]
        else {
            panic!("{:?}", pieces[1])
        };
        assert!((center - Point2::new(8.0 - r, 4.0 + r)).norm() < 1e-12);
        assert!((radius_m - r).abs() < 1e-12 && (sweep_rad - PI / 2.0).abs() < 1e-12);
        let (start, h0, k0) = pieces[1].at(0.0);
        let (end, h1, _) = pieces[1].at(pieces[1].length_m());
        assert!(
            (start - Point2::new(8.0 - r, 4.0)).norm() < 1e-12,
            "{start}"
        );
        assert!((end - Point2::new(8.0, 4.0 + r)).norm() < 1e-12, "{end}");
        assert!(h0.abs() < 1e-12 && (h1 - PI / 2.0).abs() < 1e-12 && (k0 - 1.0 / r).abs() < 1e-12);
        let Piece::Line { a, b } = pieces[2] else {
            panic!("{:?}", pieces[2])
        };
        assert!((a - Point2::new(8.0, 4.0 + r)).norm() < 1e-12 && b == Point2::new(8.0, 5.5));
        let sharp = 6.5 + 1.5;
        assert!((t.length_m() - (sharp - (2.0 - PI / 2.0) * r)).abs() < 1e-12);
    }

    #[test]
    fn a_right_turn_is_a_clockwise_arc_right_of_the_segments() {
        let r = 0.5;
        let t = path(&[(0.0, 4.0), (5.0, 4.0), (5.0, 0.0)], false, r);
        let g = TrackGeometry::new(&t);
        let arc = t.pieces()[1];
        assert!(
            matches!(arc, Piece::Arc { sweep_rad, .. } if (sweep_rad + PI / 2.0).abs() < 1e-12)
        );
        // Mid-arc, 0.1 m towards the centre (5 − r, 4 − r) is right of the track.
        let s = 5.0 - r + r * PI / 4.0;
        let (p, heading, kappa) = g.at(s);
        assert!((heading + PI / 4.0).abs() < 1e-12 && (kappa + 1.0 / r).abs() < 1e-12);
        let towards = (Point2::new(5.0 - r, 4.0 - r) - p).normalize();
        let proj = g.project(p + towards * 0.1, s, 0.5);
        assert!((proj.lateral_m + 0.1).abs() < 1e-12, "{proj:?}");
        assert!((proj.s_m - s).abs() < 1e-9 && (proj.heading_rad + PI / 4.0).abs() < 1e-12);
    }

    #[test]
    fn a_short_segment_shrinks_both_its_corners_by_the_same_factor() {
        // A 0.6 m segment between two 90° corners that each need 0.5 m at r = 0.5 m: both
        // take 0.6/1.0, radius 0.3 m, and the segment is used up.
        let t = path(
            &[(0.0, 0.0), (5.0, 0.0), (5.0, 0.6), (0.0, 0.6)],
            false,
            0.5,
        );
        let radii: Vec<f64> = t
            .pieces()
            .iter()
            .filter_map(|p| match p {
                Piece::Arc { radius_m, .. } => Some(*radius_m),
                Piece::Line { .. } => None,
            })
            .collect();
        assert_eq!(radii.len(), 2);
        assert!(radii.iter().all(|r| (r - 0.3).abs() < 1e-12), "{radii:?}");
        assert_eq!(
            t.pieces().len(),
            4,
            "lines of 4.7 m, two arcs, no middle line"
        );
        // An open path's end needs nothing: a 0.3 m first segment gives its corner 0.3 m.
        let t = path(&[(0.0, 0.0), (0.3, 0.0), (0.3, 5.0)], false, 0.5);
        assert!(
            matches!(t.pieces()[0], Piece::Arc { radius_m, .. } if (radius_m - 0.3).abs() < 1e-12)
        );
        let (start, heading) = t.start_pose();
        assert!(
            start.coords.norm() < 1e-12 && heading.abs() < 1e-12,
            "{start} {heading}"
        );
    }

    #[test]
    fn a_reversal_is_a_keyhole_of_the_corner_radius_past_the_vertex() {
        let r = 0.5;
        let t = path(&[(2.0, 5.0), (10.0, 5.0), (2.0, 5.0)], false, r);
        let pieces = t.pieces();
        assert_eq!(pieces.len(), 5, "{pieces:?}");
        assert!(
            pieces[1..4]
                .iter()
                .all(|p| matches!(p, Piece::Arc { radius_m, .. } if (radius_m - r).abs() < 1e-12))
        );
        // Away 60°, around 300°, away 60°: (7π/3)·r, reaching (1 + √3)·r past the vertex.
        assert!((t.length_m() - (16.0 + 7.0 * PI / 3.0 * r)).abs() < 1e-9);
        let reach = t.polyline().iter().map(|p| p.x).fold(f64::MIN, f64::max);
        assert!(
            (reach - (10.0 + (1.0 + 3f64.sqrt()) * r)).abs() < 1e-3,
            "{reach}"
        );
        let (dp, dh) = joins(&t);
        assert!(dp < 1e-12 && dh < 1e-12, "{dp} m, {dh} rad");
        let turned: f64 = pieces[1..4]
            .iter()
            .map(|p| match p {
                Piece::Arc { sweep_rad, .. } => *sweep_rad,
                Piece::Line { .. } => 0.0,
            })
            .sum();
        assert!(
            (turned - PI).abs() < 1e-12,
            "an exact reversal loops left: {turned}"
        );
    }

    #[test]
    fn every_rounded_path_is_tangent_continuous() {
        let r = 0.5;
        let cases = [
            path(&[(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (1.0, 5.0)], false, r),
            path(&[(2.0, 2.0), (14.0, 2.0), (14.0, 8.0), (2.0, 8.0)], true, r),
            path(&[(2.0, 2.0), (14.0, 2.0), (2.0, 2.5)], false, r),
            path(&[(2.0, 2.0), (14.0, 2.0), (2.0, 1.5)], false, r),
            path(&[(2.0, 2.0), (4.0, 2.0)], true, r),
            path(
                &[(0.0, 0.0), (0.3, 0.0), (0.3, 0.4), (2.0, 0.2), (0.0, 3.0)],
                true,
                r,
            ),
        ];
        for t in &cases {
            let (dp, dh) = joins(t);
            assert!(dp < 1e-9 && dh < 1e-9, "{t:?}: {dp} m, {dh} rad");
            // The turns add up to the polyline's: a loop turns by ±2π, the others as drawn.
            let turned: f64 = t
                .pieces()
                .iter()
                .map(|p| match p {
                    Piece::Arc { sweep_rad, .. } => *sweep_rad,
                    Piece::Line { .. } => 0.0,
                })
                .sum();
            let (_, h0) = t.start_pose();
            let g = TrackGeometry::new(t);
            let (_, h1, _) = g.at(g.length_m());
            let drawn = if t.is_closed() { 0.0 } else { h1 - h0 };
            assert!(
                ((turned - drawn + PI).rem_euclid(TAU) - PI).abs() < 1e-9,
                "{t:?}"
            );
        }
    }

    #[test]
    fn an_arc_has_its_ends_and_only_the_axis_points_it_passes_as_extremes() {
        // The quarter circle of the 90° corner at (8, 4): centre (7.5, 4.5), from its lowest
        // point to its rightmost; a clockwise quarter from the top to the right.
        let ccw = Piece::Arc {
            center: Point2::new(7.5, 4.5),
            radius_m: 0.5,
            start_rad: -PI / 2.0,
            sweep_rad: PI / 2.0,
        };
        let cw = Piece::Arc {
            center: Point2::origin(),
            radius_m: 1.0,
            start_rad: PI / 2.0,
            sweep_rad: -PI / 2.0,
        };
        for (arc, expected) in [
            (ccw, [(7.5, 4.0), (8.0, 4.5)]),
            (cw, [(0.0, 1.0), (1.0, 0.0)]),
        ] {
            let points = arc.extreme_points();
            // Both ends, then the two axis points they are (within rounding).
            assert_eq!(points.len(), 4, "{points:?}");
            for p in &points {
                assert!(
                    expected
                        .iter()
                        .any(|&(x, y)| (p - Point2::new(x, y)).norm() < 1e-12),
                    "{p} of {arc:?}"
                );
            }
        }
    }

    #[test]
    fn arc_distance_wraps_around_a_loop() {
        let g = TrackGeometry::new(&oval());
        let l = g.length_m();
        assert!((g.arc_distance(0.1, l - 0.1) - 0.2).abs() < 1e-9);
        assert!((g.arc_distance(l - 0.1, 0.1) + 0.2).abs() < 1e-9);
    }
}
