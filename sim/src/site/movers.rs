//! Things that move through the room: people and carts along routes at their own speed, and
//! people wandering an area. A mover walks on at its speed and waits only to give way to the
//! vehicle ([`Walker::step`]); the physics walks it, and every sensor sees it where the
//! physics has it at the sensor's instant.

use feel_sensors::Material;
use feel_sensors::rng::Keyed;
use nalgebra::{Point2, Rotation2, Vector2};
use rand::RngExt;

use super::world::distance_to_segment;
use crate::angle::rem_euclid;

/// Radius of a person's footprint, m: about the 0.25 m half-width of an adult's shoulders
/// (engineering estimate; an adult's shoulder breadth is 0.4–0.5 m).
pub const PERSON_RADIUS_M: f64 = 0.25;

/// What a mover is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MoverKind {
    /// A person: a disc of [`PERSON_RADIUS_M`], water-like to the radar, shadowing UWB.
    Person,
    /// A cart or forklift: a metal box (length along its motion, width), m.
    Cart {
        /// (length, width), m.
        size_m: (f64, f64),
    },
}

/// Where a mover is at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoverState {
    /// Centre, m.
    pub position_m: Point2<f64>,
    /// Heading of its motion (of its last leg while it stands), rad.
    pub heading_rad: f64,
    /// Velocity, m/s.
    pub velocity_mps: Vector2<f64>,
}

/// A route: a polyline walked at constant speed from `start_s` on, once or looped.
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    points: Vec<Point2<f64>>,
    /// Arc length at each point, m (one more for the closing leg of a loop).
    along_m: Vec<f64>,
    looped: bool,
    speed_mps: f64,
    start_s: f64,
}

impl Route {
    /// A route through `points` (at least two, legs of non-zero length) at `speed_mps` > 0
    /// from `start_s` on; `looped` goes back to the first point and round again.
    pub fn new(points: Vec<Point2<f64>>, speed_mps: f64, start_s: f64, looped: bool) -> Self {
        let mut along_m = vec![0.0];
        let n = points.len();
        let legs = if looped { n } else { n.saturating_sub(1) };
        for i in 0..legs {
            let length = (points[(i + 1) % n] - points[i]).norm();
            along_m.push(along_m[i] + length);
        }
        Self {
            points,
            along_m,
            looped,
            speed_mps,
            start_s,
        }
    }

    /// Length of one pass, m.
    pub fn length_m(&self) -> f64 {
        self.along_m.last().copied().unwrap_or(0.0)
    }

    /// Walking speed, m/s.
    pub fn speed_mps(&self) -> f64 {
        self.speed_mps
    }

    /// The route's points, m.
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// The line its walker follows, m: the points, and the first again to close a loop.
    pub fn walked_line(&self) -> Vec<Point2<f64>> {
        let closing = self.points.first().filter(|_| self.looped);
        self.points.iter().chain(closing).copied().collect()
    }

    /// Where the route puts its walker at `t_s` when nothing stops it: at the first point
    /// before `start_s`, at the last after a single pass.
    pub fn state_at(&self, t_s: f64) -> MoverState {
        let walked = (t_s - self.start_s).max(0.0) * self.speed_mps;
        self.state_walked(walked, t_s > self.start_s)
    }

    /// Where the walker is after `walked_m` along the route, walking on or standing.
    pub fn state_walked(&self, walked_m: f64, walking: bool) -> MoverState {
        let n = self.points.len();
        let total = self.length_m();
        let (s, moving) = if self.looped && total > 0.0 {
            (rem_euclid(walked_m, total), walking)
        } else {
            (walked_m.min(total), walking && walked_m < total)
        };
        let leg = self.along_m[1..]
            .iter()
            .position(|&end| s < end)
            .unwrap_or(self.along_m.len().saturating_sub(2));
        let (a, b) = (self.points[leg], self.points[(leg + 1) % n]);
        let length = self.along_m[leg + 1] - self.along_m[leg];
        let dir = (b - a) / length;
        MoverState {
            position_m: a + dir * (s - self.along_m[leg]).min(length),
            heading_rad: dir.y.atan2(dir.x),
            velocity_mps: if moving {
                dir * self.speed_mps
            } else {
                Vector2::zeros()
            },
        }
    }

    /// When the walk starts, s.
    pub fn start_s(&self) -> f64 {
        self.start_s
    }
}

/// Gap a mover keeps from the vehicle: it waits while the vehicle is within its own reach,
/// the mover's and this of the next stretch of its route, m (an engineering estimate of
/// the room people leave a moving robot).
pub const YIELD_GAP_M: f64 = 0.3;
/// The stretch of route ahead a mover checks for the vehicle while the vehicle moves, m; while
/// it stands, only the next step (a person walks past a stopped robot).
pub const YIELD_LOOKAHEAD_M: f64 = 1.0;

/// A mover on its way: how far it has walked, and whether it waits for the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct Walker {
    /// Who walks.
    pub mover: Mover,
    walked_m: f64,
    state: MoverState,
}

impl Walker {
    /// `mover` at the start of its route.
    pub fn new(mover: Mover) -> Self {
        let state = mover.route.state_walked(0.0, false);
        Self {
            mover,
            walked_m: 0.0,
            state,
        }
    }

    /// Where it is now.
    pub fn state(&self) -> &MoverState {
        &self.state
    }

    /// One step of `dt_s` ending at `t_s`: walks on unless the vehicle, `vehicle_reach_m`
    /// about `vehicle_m` and moving when `vehicle_moving`, stands in the way ahead (within
    /// [`YIELD_GAP_M`] of the route's next [`YIELD_LOOKAHEAD_M`], or of its next step while
    /// the vehicle stands): people give way to the robot, as they do.
    pub fn step(
        &mut self,
        t_s: f64,
        dt_s: f64,
        vehicle_m: Point2<f64>,
        vehicle_reach_m: f64,
        vehicle_moving: bool,
    ) {
        let route = &self.mover.route;
        let started = t_s > route.start_s;
        let step = route.speed_mps * dt_s;
        let ahead = if vehicle_moving {
            YIELD_LOOKAHEAD_M
        } else {
            step
        };
        let here = self.state.position_m;
        let clear = vehicle_reach_m + self.mover.reach_m() + YIELD_GAP_M;
        // Only a vehicle within reach of the stretch ahead can be in the way.
        let blocked = self.mover.yields && (vehicle_m - here).norm() < ahead + clear && {
            let there = route.state_walked(self.walked_m + ahead, true).position_m;
            distance_to_segment(vehicle_m, here, there) < clear
                // Already closer than the gap (the vehicle came to it): walk away, not into it.
                && (there - vehicle_m).norm() < (here - vehicle_m).norm() + 1e-9
        };
        let walking = started && !blocked;
        if walking {
            self.walked_m += step;
        }
        self.state = route.state_walked(self.walked_m, walking);
    }
}

/// One mover of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Mover {
    /// What it is.
    pub kind: MoverKind,
    /// Where it goes.
    pub route: Route,
    /// Whether it gives way to the vehicle (see [`Walker::step`]).
    pub yields: bool,
}

impl Mover {
    /// Its material: a person's body, or a cart's metal.
    pub fn material(&self) -> Material {
        match self.kind {
            MoverKind::Person => Material::Person,
            MoverKind::Cart { .. } => Material::Metal,
        }
    }

    /// Its outline at `state`, as the sensors see it.
    pub fn moving(&self, state: &MoverState) -> feel_sensors::Moving {
        let shape = match self.kind {
            MoverKind::Person => feel_sensors::MovingShape::Circle {
                center: state.position_m,
                radius_m: PERSON_RADIUS_M,
            },
            MoverKind::Cart { size_m: (l, w) } => {
                let rot = Rotation2::new(state.heading_rad);
                feel_sensors::MovingShape::Polygon {
                    points: [(-l, -w), (l, -w), (l, w), (-l, w)]
                        .iter()
                        .map(|&(x, y)| state.position_m + rot * Vector2::new(x / 2.0, y / 2.0))
                        .collect(),
                }
            }
        };
        feel_sensors::Moving {
            shape,
            velocity_mps: state.velocity_mps,
            material: self.material(),
        }
    }

    /// Farthest point of its outline from its centre, m.
    pub fn reach_m(&self) -> f64 {
        match self.kind {
            MoverKind::Person => PERSON_RADIUS_M,
            MoverKind::Cart { size_m: (l, w) } => l.hypot(w) / 2.0,
        }
    }
}

/// `count` people wandering the rectangle `region` (two corners, m) at `speed_mps`: each
/// walks straight legs between waypoints drawn uniformly in the region, keyed by the run
/// seed, the walker and the leg, for at least `duration_s`.
pub fn wanderers(
    keyed: Keyed,
    first_index: u64,
    region: (Point2<f64>, Point2<f64>),
    count: usize,
    speed_mps: f64,
    duration_s: f64,
) -> Vec<Mover> {
    let (lo, hi) = (region.0.inf(&region.1), region.0.sup(&region.1));
    (0..count as u64)
        .map(|k| {
            let mut points: Vec<Point2<f64>> = Vec::new();
            let mut length = 0.0;
            let mut leg = 0;
            while points.len() < 2 || length < speed_mps * duration_s {
                let rng = &mut keyed.draws(first_index + k, leg);
                leg += 1;
                let p = Point2::new(
                    lo.x + (hi.x - lo.x) * rng.random::<f64>(),
                    lo.y + (hi.y - lo.y) * rng.random::<f64>(),
                );
                if let Some(&last) = points.last() {
                    let step = (p - last).norm();
                    if step < 1e-6 {
                        continue;
                    }
                    length += step;
                }
                points.push(p);
            }
            Mover {
                kind: MoverKind::Person,
                route: Route::new(points, speed_mps, 0.0, false),
                yields: true,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_route_is_walked_at_its_speed_and_stands_before_and_after() {
        let r = Route::new(
            vec![
                Point2::new(0.0, 0.0),
                Point2::new(4.0, 0.0),
                Point2::new(4.0, 3.0),
            ],
            1.0,
            2.0,
            false,
        );
        assert_eq!(r.state_at(0.0).position_m, Point2::new(0.0, 0.0));
        assert_eq!(r.state_at(0.0).velocity_mps, Vector2::zeros());
        assert_eq!(r.state_at(4.5).position_m, Point2::new(2.5, 0.0));
        assert_eq!(r.state_at(4.5).velocity_mps, Vector2::new(1.0, 0.0));
        assert!((r.state_at(7.5).position_m - Point2::new(4.0, 1.5)).norm() < 1e-12);
        assert_eq!(r.state_at(20.0).position_m, Point2::new(4.0, 3.0));
        assert_eq!(r.state_at(20.0).velocity_mps, Vector2::zeros());
    }

    #[test]
    fn a_looped_route_comes_round_to_its_start() {
        let r = Route::new(
            vec![
                Point2::new(0.0, 0.0),
                Point2::new(3.0, 0.0),
                Point2::new(3.0, 4.0),
            ],
            2.0,
            0.0,
            true,
        );
        // 3 + 4 + 5 = 12 m a pass, 6 s at 2 m/s.
        assert_eq!(r.length_m(), 12.0);
        assert!((r.state_at(6.0).position_m - Point2::new(0.0, 0.0)).norm() < 1e-12);
        let back = r.state_at(6.0 - 1.25);
        assert!((back.position_m - Point2::new(1.5, 2.0)).norm() < 1e-12);
        assert!((back.velocity_mps - Vector2::new(-1.2, -1.6)).norm() < 1e-12);
    }

    /// The drawn line is the walked one: a loop's closes back to its start, and its length is
    /// a pass's (3 + 4 + 5 m); an open route ends at its last point.
    #[test]
    fn the_walked_line_closes_a_loop_and_leaves_an_open_route_open() {
        let points = vec![
            Point2::new(0.0, 0.0),
            Point2::new(3.0, 0.0),
            Point2::new(3.0, 4.0),
        ];
        let length =
            |line: &[Point2<f64>]| -> f64 { line.windows(2).map(|w| (w[1] - w[0]).norm()).sum() };
        let looped = Route::new(points.clone(), 1.0, 0.0, true);
        let line = looped.walked_line();
        assert_eq!(line.len(), 4);
        assert_eq!(line.first(), line.last());
        assert_eq!(length(&line), 12.0);
        assert_eq!(length(&line), looped.length_m());
        let open = Route::new(points.clone(), 1.0, 0.0, false);
        assert_eq!(open.walked_line(), points);
        assert_eq!(length(&open.walked_line()), open.length_m());
    }

    #[test]
    fn a_walker_waits_for_the_vehicle_in_its_way_and_walks_on_when_it_has_passed() {
        let route = Route::new(
            vec![Point2::new(0.0, 0.0), Point2::new(0.0, 4.0)],
            1.0,
            0.0,
            false,
        );
        let mut w = Walker::new(Mover {
            kind: MoverKind::Person,
            route,
            yields: true,
        });
        let dt = 0.001;
        // The vehicle crosses the walker's way at y = 1.5, moving.
        let vehicle = Point2::new(0.5, 1.5);
        for k in 1..=1000 {
            w.step(f64::from(k) * dt, dt, vehicle, 0.23, true);
        }
        // It stopped where the vehicle came within the gap of its next metre: y + 1 m of
        // route passes 0.5 m from the vehicle, under 0.23 + 0.25 + 0.3 = 0.78 m.
        let y = w.state().position_m.y;
        assert!(
            y < 1.0 && w.state().velocity_mps == Vector2::zeros(),
            "at y {y}"
        );
        // Once the vehicle is gone it walks on at its speed.
        for k in 1001..=2000 {
            w.step(f64::from(k) * dt, dt, Point2::new(5.0, 1.5), 0.23, true);
        }
        assert!((w.state().position_m.y - (y + 1.0)).abs() < 1e-9);
        assert_eq!(w.state().velocity_mps, Vector2::new(0.0, 1.0));
    }

    #[test]
    fn wanderers_stay_in_their_region_and_walk_long_enough() {
        let keyed = Keyed::new(3, "movers");
        let region = (Point2::new(1.0, 2.0), Point2::new(5.0, 4.0));
        let w = wanderers(keyed, 0, region, 3, 1.0, 30.0);
        assert_eq!(w.len(), 3);
        for m in &w {
            assert!(m.route.length_m() >= 30.0);
            for p in m.route.points() {
                assert!((1.0..=5.0).contains(&p.x) && (2.0..=4.0).contains(&p.y));
            }
        }
        assert_ne!(w[0].route, w[1].route);
        assert_eq!(w, wanderers(keyed, 0, region, 3, 1.0, 30.0));
    }
}
