//! The world as the sensors see it: line segments and circles, each of a [`Material`], and the
//! [`Geometry`] queries the radar and UWB models need.

use nalgebra::{Point2, Vector2};

/// Building and furniture materials, with their radar and UWB behaviour in [`Material::props`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Material {
    /// Load-bearing walls and floors.
    Concrete,
    /// Plasterboard partition walls.
    Drywall,
    /// Desks, shelves, doors.
    Wood,
    /// Cabinets, machines, racks.
    Metal,
    /// Windows, glass partitions.
    Glass,
    /// Potted plants (mostly water).
    Plant,
}

/// A straight wall or obstacle edge from `a` to `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// First end point, m.
    pub a: Point2<f64>,
    /// Second end point, m.
    pub b: Point2<f64>,
    /// What the segment is made of.
    pub material: Material,
}

/// A closed solid obstacle outline (boxes, furniture), counter-clockwise vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    /// Vertices in world coordinates, m, counter-clockwise; the last joins the first.
    pub points: Vec<Point2<f64>>,
    /// What the obstacle is made of.
    pub material: Material,
}

/// A round obstacle (column, plant pot, chair base).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Centre, m.
    pub center: Point2<f64>,
    /// Radius, m.
    pub radius_m: f64,
    /// What the circle is made of.
    pub material: Material,
}

/// The first surface a ray meets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Distance from the ray's origin, m.
    pub distance_m: f64,
    /// Unit surface normal at the hit, facing the ray's origin.
    pub normal: Vector2<f64>,
    /// Material of the surface hit.
    pub material: Material,
}

/// Geometric queries the sensor models make of the world.
pub trait Geometry {
    /// The first surface hit by the ray from `origin` along the unit vector `dir` within
    /// `max_m`, if any.
    fn ray_cast(&self, origin: Point2<f64>, dir: Vector2<f64>, max_m: f64) -> Option<RayHit>;

    /// Calls `visit(material, thickness_m)` for every obstacle the segment `a`–`b` passes
    /// through (UWB non-line-of-sight), with the length of the segment inside it
    /// (thin walls count as their material's nominal wall thickness).
    fn crossings(&self, a: Point2<f64>, b: Point2<f64>, visit: &mut dyn FnMut(Material, f64));
}

/// A world made of segments and circles: what the simulator builds from a world file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// Thin walls (outer walls, partitions).
    pub segments: Vec<Segment>,
    /// Solid obstacles with an outline.
    pub polygons: Vec<Polygon>,
    /// Round obstacles.
    pub circles: Vec<Circle>,
}
