//! Whether the radar sees something in the vehicle's protective field
//! ([`crate::vehicle::safety`]): the field's test on a point cloud.

use feel_sensors::radar::RadarPoint;
use nalgebra::Point2;

use crate::site::world::distance_to_segment;

use crate::vehicle::VehicleParams;
use crate::vehicle::safety::SafetyField;

/// Confirmed: this many returns in the field (one return may be a false alarm).
const CONFIRMING_RETURNS: usize = 2;

/// Whether the radar's `points` (its frame: x forward, y left), placed at the pose
/// (`position_m`, `heading_rad`) the vehicle steers by, hold two returns or more within the
/// vehicle's half-width plus `field`'s margin of the `route` ahead (a polyline, m).
/// `route` is turned into the radar's frame once (reused in `route_local`), and a return
/// farther than the route can reach is passed over on its range alone.
pub fn occupied(
    field: &SafetyField,
    points: &[RadarPoint],
    (position_m, heading_rad): (Point2<f64>, f64),
    route: &[Point2<f64>],
    route_local: &mut Vec<Point2<f64>>,
) -> bool {
    let half = VehicleParams::default().width_m / 2.0 + field.margin_m;
    let (sin, cos) = heading_rad.sin_cos();
    route_local.clear();
    route_local.extend(route.iter().map(|q| {
        let d = q - position_m;
        Point2::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y)
    }));
    let reach = route_local
        .iter()
        .map(|q| q.coords.norm())
        .fold(0.0, f64::max)
        + half;
    // The whole route's box: a return outside it, widened, is near no leg.
    let (lo, hi) = route_local.iter().fold(
        (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), q| (lo.inf(q), hi.sup(q)),
    );
    points
        .iter()
        .filter(|p| {
            if p.range_m > reach {
                return false;
            }
            let (s, c) = p.azimuth_rad.sin_cos();
            let q = Point2::new(p.range_m * c, p.range_m * s);
            in_box(q, lo, hi, half)
                && route_local.windows(2).any(|leg| {
                    in_box(q, leg[0].inf(&leg[1]), leg[0].sup(&leg[1]), half)
                        && distance_to_segment(q, leg[0], leg[1]) <= half
                })
        })
        .nth(CONFIRMING_RETURNS - 1)
        .is_some()
}

/// Margin of [`in_box`], m (far above the rounding of a distance).
const BOX_MARGIN_M: f64 = 1e-9;

/// Whether `q` lies in the box `lo`–`hi` widened by `half`, m: a point outside is farther
/// than `half` from anything in the box (a leg, the route), and its distance is not computed.
#[inline]
fn in_box(q: Point2<f64>, lo: Point2<f64>, hi: Point2<f64>, half: f64) -> bool {
    let reach = half + BOX_MARGIN_M;
    q.x >= lo.x - reach && q.x <= hi.x + reach && q.y >= lo.y - reach && q.y <= hi.y + reach
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f64, y: f64) -> RadarPoint {
        RadarPoint {
            range_m: x.hypot(y),
            azimuth_rad: y.atan2(x),
            radial_mps: 0.0,
            snr: 100.0,
            ghost: false,
        }
    }

    #[test]
    fn the_leg_s_box_refuses_only_points_its_distance_refuses() {
        // Points on a grid about a slanted leg, at the box's edge and just inside the
        // distance: the box never refuses one the distance takes.
        let (a, b, half) = (Point2::new(0.3, -0.2), Point2::new(1.4, 0.5), 0.35);
        let (mut near, mut boxed) = (0, 0);
        for i in -40..=60 {
            for j in -40..=40 {
                let q = Point2::new(0.03 * f64::from(i), 0.025 * f64::from(j));
                let by_distance = distance_to_segment(q, a, b) <= half;
                let by_box = in_box(q, a.inf(&b), a.sup(&b), half);
                assert!(by_box || !by_distance, "{q}");
                near += usize::from(by_distance);
                boxed += usize::from(by_box);
            }
        }
        assert!(
            near > 300 && boxed > near,
            "{near} near, {boxed} in the box"
        );
        // On the box's edge, exactly `half` from the leg's end: in.
        let (o, ahead) = (Point2::new(0.0, 0.0), Point2::new(2.0, 0.0));
        assert!(in_box(Point2::new(-half, 0.0), o, ahead, half));
        assert_eq!(distance_to_segment(Point2::new(-half, 0.0), o, ahead), half);
    }

    #[test]
    fn two_returns_near_the_route_ahead_occupy_the_field_one_or_aside_do_not() {
        let f = SafetyField::default();
        let buffer = &mut Vec::new();
        let mut occ = |points: &[(f64, f64)], pose, route: &[(f64, f64)]| {
            let points: Vec<RadarPoint> = points.iter().map(|&(x, y)| point(x, y)).collect();
            let route: Vec<Point2<f64>> = route.iter().map(|&(x, y)| Point2::new(x, y)).collect();
            occupied(&f, &points, pose, &route, buffer)
        };
        let here = (Point2::new(0.0, 0.0), 0.0);
        let straight = [(0.0, 0.0), (1.7, 0.0)];
        assert!(occ(&[(1.0, 0.0), (1.0, 0.1)], here, &straight));
        assert!(!occ(&[(1.0, 0.0)], here, &straight), "one is not confirmed");
        assert!(!occ(&[(1.0, 0.5), (1.0, 0.6)], here, &straight), "beside");
        assert!(!occ(&[(2.0, 0.0), (2.0, 0.1)], here, &straight), "beyond");
        // The route bends left: a return beside the straight line but on the bend counts, one
        // straight ahead does not.
        let bend = [(0.0, 0.0), (0.8, 0.0), (1.2, 0.8)];
        assert!(occ(&[(1.1, 0.6), (1.0, 0.5)], here, &bend));
        assert!(!occ(&[(1.6, 0.0), (1.6, 0.05)], here, &bend));
        // Seen from another pose: the same returns, turned and moved with it.
        let turned = (Point2::new(5.0, 5.0), std::f64::consts::FRAC_PI_2);
        assert!(occ(
            &[(1.0, 0.0), (1.0, 0.1)],
            turned,
            &[(5.0, 5.0), (5.0, 6.7)]
        ));
        assert!(!occ(&[(1.0, 0.0), (1.0, 0.1)], turned, &straight));
    }
}
