//! Tracks the vehicle follows: a straight line, an oval race track or a polyline, as a chain
//! of line and arc pieces parametrised by arc length.

use std::f64::consts::{PI, TAU};

use nalgebra::{Point2, Vector2};

/// Largest spacing of [`Track::polyline`] points on arcs, m.
const POLYLINE_ARC_SPACING_M: f64 = 0.05;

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
    /// A polyline through `points`; `closed` joins the last point to the first.
    Path {
        /// Vertices, m.
        points: Vec<Point2<f64>>,
        /// Whether the path is a loop.
        closed: bool,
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
    /// Counter-clockwise arc around `center` from angle `start_rad` over `sweep_rad` > 0.
    Arc {
        /// Centre, m.
        center: Point2<f64>,
        /// Radius, m.
        radius_m: f64,
        /// Polar angle of the start point about the centre, rad.
        start_rad: f64,
        /// Angle swept counter-clockwise, rad.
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
            } => radius_m * sweep_rad,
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
                ..
            } => {
                let phi = start_rad + s / radius_m;
                (
                    center + Vector2::new(phi.cos(), phi.sin()) * radius_m,
                    phi + PI / 2.0,
                    1.0 / radius_m,
                )
            }
        }
    }

    /// Curvature, 1/m, positive turning left.
    pub fn curvature(&self) -> f64 {
        match *self {
            Piece::Line { .. } => 0.0,
            Piece::Arc { radius_m, .. } => 1.0 / radius_m,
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
                let r = p - center;
                let delta = (r.y.atan2(r.x) - start_rad).rem_euclid(TAU);
                // Beyond the end: snap to whichever end is angularly closer.
                let delta = if delta <= sweep_rad {
                    delta
                } else if delta - sweep_rad < TAU - delta {
                    sweep_rad
                } else {
                    0.0
                };
                let phi = start_rad + delta;
                let q = center + Vector2::new(phi.cos(), phi.sin()) * radius_m;
                (
                    delta * radius_m,
                    (p - q).norm(),
                    radius_m - r.norm(),
                    phi + PI / 2.0,
                )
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
            Track::Path { points, closed } => {
                let n = points.len();
                let joins = if *closed { n } else { n.saturating_sub(1) };
                (0..joins)
                    .map(|i| Piece::Line {
                        a: points[i],
                        b: points[(i + 1) % n],
                    })
                    .collect()
            }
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

    /// Index of the piece holding arc length `s` (wrapped for loops, clamped for open
    /// tracks), m, and `s` measured from that piece's start.
    fn locate(&self, s: f64) -> (usize, f64) {
        let s = if self.closed {
            s.rem_euclid(self.length_m)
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
            let w = (d + l / 2.0).rem_euclid(l) - l / 2.0;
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

    #[test]
    fn arc_distance_wraps_around_a_loop() {
        let g = TrackGeometry::new(&oval());
        let l = g.length_m();
        assert!((g.arc_distance(0.1, l - 0.1) - 0.2).abs() < 1e-9);
        assert!((g.arc_distance(l - 0.1, 0.1) + 0.2).abs() < 1e-9);
    }
}
