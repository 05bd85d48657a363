//! Floor plans in: `feel import ros-map` ([`ros_map`]: a ROS `map_server` YAML and its PGM or
//! PNG occupancy image, traced by [`contour`]) and `feel import svg` ([`svg`]: a drawn plan).
//! Both end in a [`Plan`], pieces in a frame of their own (metres, y up), which this module
//! moves into the room and writes as a world file with no anchors (docs/sites.md).
//!
//! Owns: the importers. May use: `site::spec`, `site::world`, `error` (whose
//! [`LoadError`] every importer returns).

pub mod contour;
pub mod image;
pub mod pgm;
pub mod ros_map;
pub mod svg;

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Point2;

use super::spec::{MaterialSpec, Xy};
use super::world::{MAX_ROOM_M, is_convex_ccw, parse_world, signed_area2};
use crate::error::{LoadError, invalid};

/// What an importer made.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The world file (docs/formats.md), `anchors: []`; it loads with `load_world`.
    pub ron: String,
    /// What was done, one fact a line: counts, the coordinate transform, what was dropped.
    pub notes: Vec<String>,
    /// Occupied groups dropped as specks (ROS maps; 0 for SVG).
    pub specks_dropped: usize,
    /// The files read: the ROS map's YAML and image, or the SVG plan (none from memory).
    pub inputs: Vec<std::path::PathBuf>,
}

/// One piece of a plan in the importer's frame (metres, x right, y up).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Piece {
    /// A thin wall between two points, m.
    Wall(Xy, Xy),
    /// A convex polygon, absolute vertices, m (either winding).
    Polygon(Vec<Xy>),
    /// A disc: centre and radius, m.
    Circle(Xy, f64),
}

/// A plan in the importer's frame: its pieces, each with its material.
#[derive(Debug, Default)]
pub(crate) struct Plan {
    /// Pieces with their material, in output order.
    pub pieces: Vec<(Piece, MaterialSpec)>,
}

/// Coordinates are written to the micrometre: exact enough, and readable.
fn q(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

fn xy((x, y): Xy) -> String {
    format!("({:?}, {:?})", q(x), q(y))
}

impl Plan {
    /// The bounding box of every piece, m: (lower-left, upper-right); `None` for no pieces.
    pub fn bounds(&self) -> Option<(Xy, Xy)> {
        let mut points: Vec<(Xy, f64)> = Vec::new();
        for (piece, _) in &self.pieces {
            match piece {
                Piece::Wall(a, b) => points.extend([(*a, 0.0), (*b, 0.0)]),
                Piece::Polygon(pts) => points.extend(pts.iter().map(|&p| (p, 0.0))),
                Piece::Circle(c, r) => points.push((*c, *r)),
            }
        }
        let first = points.first()?;
        let init = (
            (first.0.0 - first.1, first.0.1 - first.1),
            (first.0.0 + first.1, first.0.1 + first.1),
        );
        Some(points.iter().fold(init, |(lo, hi), &((x, y), r)| {
            (
                (lo.0.min(x - r), lo.1.min(y - r)),
                (hi.0.max(x + r), hi.1.max(y + r)),
            )
        }))
    }

    /// The world file: the room spans `lo` to `hi` of the importer's frame plus `margin_m`
    /// on every side; a point p of that frame lands at p − lo + (margin, margin). `header`
    /// lines become `//` comments at the top. Walls shorter than 1 µm and circles smaller are
    /// left out. The text
    /// is loaded once before it is returned, so what an importer hands out always loads.
    pub fn to_world(
        &self,
        path: &Path,
        header: &[String],
        description: &str,
        (lo, hi): (Xy, Xy),
        margin_m: f64,
    ) -> Result<String, LoadError> {
        if !(margin_m.is_finite() && margin_m >= 0.0) {
            return Err(invalid(
                path,
                "margin",
                margin_m,
                "allowed: a finite number ≥ 0, m",
            ));
        }
        let finite = |&(x, y): &Xy| x.is_finite() && y.is_finite();
        let all_finite = self.pieces.iter().all(|(piece, _)| match piece {
            Piece::Wall(a, b) => finite(a) && finite(b),
            Piece::Polygon(pts) => pts.iter().all(finite),
            Piece::Circle(c, r) => finite(c) && r.is_finite(),
        });
        if !all_finite {
            return Err(invalid(
                path,
                "geometry",
                "a coordinate that is not finite",
                "allowed: finite coordinates (check the transforms and the scale)",
            ));
        }
        let size = (hi.0 - lo.0 + 2.0 * margin_m, hi.1 - lo.1 + 2.0 * margin_m);
        let side_ok = |s: f64| s.is_finite() && s > 0.0 && q(s) <= MAX_ROOM_M;
        if !(side_ok(size.0) && side_ok(size.1)) {
            return Err(invalid(
                path,
                "extent",
                format!("{} × {} m (margin included)", size.0, size.1),
                format!(
                    "allowed: a room of at most {MAX_ROOM_M} m a side and more than nothing (check the scale or resolution)"
                ),
            ));
        }
        let to_room = |(x, y): Xy| (x - lo.0 + margin_m, y - lo.1 + margin_m);
        let mut out = String::new();
        for line in header {
            let _ = writeln!(out, "// {line}");
        }
        let _ = writeln!(
            out,
            "World(\n    description: {},\n    size: {},\n    obstacles: [",
            ron_string(description),
            xy(size)
        );
        for (piece, material) in &self.pieces {
            let (shape, at) = match piece {
                Piece::Wall(a, b) => {
                    write_wall(&mut out, to_room(*a), to_room(*b), *material);
                    continue;
                }
                Piece::Polygon(pts) => {
                    let pts: Vec<Xy> = pts.iter().map(|&p| to_room(p)).collect();
                    let n = pts.len().max(1) as f64;
                    let at = (
                        pts.iter().map(|p| p.0).sum::<f64>() / n,
                        pts.iter().map(|p| p.1).sum::<f64>() / n,
                    );
                    let rel: Vec<Xy> = pts
                        .iter()
                        .map(|p| (q(q(p.0) - q(at.0)), q(q(p.1) - q(at.1))))
                        .collect();
                    if !convex(&rel) {
                        // Concave, or degenerate once written: its outline as walls.
                        for (i, &a) in pts.iter().enumerate() {
                            let b = pts[(i + 1) % pts.len()];
                            write_wall(&mut out, a, b, *material);
                        }
                        continue;
                    }
                    let rel: Vec<String> = rel.iter().map(|&p| xy(p)).collect();
                    (format!("Polygon(points: [{}])", rel.join(", ")), at)
                }
                // A circle smaller than 1 µm once written is left out, as short walls are.
                Piece::Circle(_, r) if q(*r) <= 0.0 => continue,
                Piece::Circle(c, r) => (format!("Circle(radius: {:?})", q(*r)), to_room(*c)),
            };
            let _ = writeln!(
                out,
                "        (shape: {shape}, at: {}, material: {material:?}),",
                xy(at)
            );
        }
        out.push_str("    ],\n    // Surveyed positions go here (at least 3): docs/sites.md.\n    anchors: [],\n)\n");
        parse_world(path, &out).map_err(|e| {
            invalid(
                path,
                "output",
                e,
                "allowed: a world that loads (please report this plan)",
            )
        })?;
        Ok(out)
    }
}

/// Appends a wall obstacle line, unless it is shorter than 1 µm once written.
fn write_wall(out: &mut String, a: Xy, b: Xy, material: MaterialSpec) {
    if (q(a.0) - q(b.0)).hypot(q(a.1) - q(b.1)) >= 1e-6 {
        let _ = writeln!(
            out,
            "        (shape: Wall(to: {}), at: {}, material: {material:?}),",
            xy(b),
            xy(a)
        );
    }
}

/// Whether written points make a polygon the loader takes: ≥ 3, an area, convex.
fn convex(points: &[Xy]) -> bool {
    let mut pts: Vec<Point2<f64>> = points.iter().map(|&(x, y)| Point2::new(x, y)).collect();
    let area2 = signed_area2(&pts);
    if pts.len() < 3 || !area2.is_finite() || area2.abs() < 1e-9 {
        return false;
    }
    if area2 < 0.0 {
        pts.reverse();
    }
    is_convex_ccw(&pts)
}

/// `+ 1.2500` or `− 1.2500`: an offset to add, m, for the frame notes.
pub(crate) fn plus(v: f64) -> String {
    format!("{} {:.4}", if v < 0.0 { '−' } else { '+' }, v.abs())
}

/// A RON string literal.
fn ron_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}
