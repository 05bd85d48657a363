//! `feel import ros-map MAP.yaml`: a ROS `map_server` map (a YAML of `key: value` lines and
//! a PGM or PNG occupancy image) to a world of walls (docs/sites.md).
//!
//! Occupancy follows map_server (ROS wiki, "map_server"; Nav2 map_io): the grey level x of a
//! pixel (the mean of its colour channels, alpha aside) gives p = (255 − x)/255, or x/255
//! with `negate: 1`; p > `occupied_thresh` is occupied, p < `free_thresh` free, anything else
//! unknown. `mode: scale` also makes every pixel that is not fully opaque unknown (its
//! in-between grey levels, a gradient to map_server, are unknown here: a world is walls or
//! floor); `mode: raw` takes x itself as the occupancy in per cent (0–100, above that
//! unknown) and ignores `negate`.
//!
//! The YAML is read by a small parser of flat `key: value` lines (values plain or quoted
//! scalars, `origin` a flow list `[x, y, yaw]`, `#` comments): that is all map_server writes
//! and reads, each error names its line, and it spares a dependency on a YAML crate (the
//! common one, serde_yaml, is unmaintained).

use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::contour::{Grid, simplify_closed};
use super::image::{Raster, decode_image};
use super::{Imported, Piece, Plan, plus};
use crate::error::{LoadError, invalid};
use crate::site::spec::{MaterialSpec, Xy};

/// How a map's grey levels become occupancy (`mode:`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Thresholds on p give occupied, free or unknown (the default).
    Trinary,
    /// As trinary; pixels with any transparency are unknown.
    Scale,
    /// The grey level is the occupancy in per cent; above 100 unknown.
    Raw,
}

/// What unknown cells become (`--unknown`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum UnknownAs {
    /// Obstacles: the vehicle keeps out of what the map never saw (the default).
    #[default]
    Occupied,
    /// Floor.
    Free,
}

impl FromStr for UnknownAs {
    type Err = String;

    /// `occupied` or `free`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "occupied" => Ok(Self::Occupied),
            "free" => Ok(Self::Free),
            _ => Err(format!("`{s}`; allowed: occupied, free")),
        }
    }
}

/// A rectangle of the map frame (m) whose walls get their own material (`--region`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    /// Lower-left corner in the map frame (the YAML's `origin` frame), m.
    pub lo: Xy,
    /// Upper-right corner, m.
    pub hi: Xy,
    /// Material of the walls whose midpoint lies inside.
    pub material: MaterialSpec,
}

impl FromStr for Region {
    type Err = String;

    /// `x0,y0,x1,y1=Material`, corners in either order, m.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("`{s}`; allowed: x0,y0,x1,y1=Material (map frame, m)");
        let (corners, material) = s.split_once('=').ok_or_else(bad)?;
        let v: Vec<f64> = corners
            .split(',')
            .map(|t| t.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect::<Option<_>>()
            .ok_or_else(bad)?;
        let [x0, y0, x1, y1] = v[..] else {
            return Err(bad());
        };
        Ok(Self {
            lo: (x0.min(x1), y0.min(y1)),
            hi: (x0.max(x1), y0.max(y1)),
            material: material.parse()?,
        })
    }
}

/// How to import a map (the command line's options).
#[derive(Clone, Debug, PartialEq)]
pub struct RosMapOptions {
    /// Material of every wall outside the regions (`--material`, default Concrete).
    pub material: MaterialSpec,
    /// Rectangles with their own material; the first that holds a wall's midpoint wins.
    pub regions: Vec<Region>,
    /// What unknown cells become.
    pub unknown: UnknownAs,
    /// Occupied groups of fewer cells than this are dropped as specks (default 4).
    pub min_speck_cells: usize,
    /// Free floor around the known cells' bounding box, m (default 0.5).
    pub margin_m: f64,
}

impl Default for RosMapOptions {
    fn default() -> Self {
        Self {
            material: MaterialSpec::Concrete,
            regions: Vec::new(),
            unknown: UnknownAs::Occupied,
            min_speck_cells: 4,
            margin_m: 0.5,
        }
    }
}

/// A map's YAML.
#[derive(Clone, Debug, PartialEq)]
pub struct MapMeta {
    /// The image as written (relative to the YAML's folder unless absolute).
    pub image: String,
    /// Cell size, m.
    pub resolution_m: f64,
    /// Pose of the image's lower-left pixel in the map frame: x, y (m) and yaw (rad,
    /// counter-clockwise).
    pub origin: (f64, f64, f64),
    /// Dark is free, light occupied.
    pub negate: bool,
    /// p above this is occupied (default 0.65).
    pub occupied_thresh: f64,
    /// p below this is free (default 0.196).
    pub free_thresh: f64,
    /// Grey levels to occupancy.
    pub mode: Mode,
    /// Keys map_server does not know, with their lines (ignored).
    pub ignored: Vec<(usize, String)>,
}

/// The scalar text of a YAML value: quotes removed.
fn unquote(v: &str) -> &str {
    let quoted = v.len() >= 2
        && ((v.starts_with('"') && v.ends_with('"')) || (v.starts_with('\'') && v.ends_with('\'')));
    if quoted { &v[1..v.len() - 1] } else { v }
}

/// The line without its `#` comment (a `#` at the start or after white space, outside quotes).
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut prev_space = true;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') if prev_space => return &line[..i],
            _ => {}
        }
        prev_space = c.is_whitespace();
    }
    line
}

/// The keys map_server reads.
const KNOWN: [&str; 7] = [
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
];

/// Parses a map YAML; errors name `path`, the line, the key, the value and what is allowed.
pub fn parse_map_yaml(path: &Path, text: &str) -> Result<MapMeta, LoadError> {
    let mut fields: Vec<(usize, &str, &str)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = strip_comment(raw).trim_end();
        if line.trim().is_empty() || line == "---" || line == "..." {
            continue;
        }
        let err = |message: String| LoadError::Line {
            path: path.to_path_buf(),
            line: i + 1,
            message,
        };
        if line.starts_with(char::is_whitespace) {
            return Err(err(format!(
                "{:?}: an indented line; allowed: flat `key: value` lines (origin as [x, y, yaw])",
                line.trim()
            )));
        }
        let Some((key, value)) = line.split_once(':') else {
            return Err(err(format!(
                "{line:?}; allowed: `key: value` (image, resolution, origin, negate, occupied_thresh, free_thresh, mode)"
            )));
        };
        let key = unquote(key.trim());
        if fields.iter().any(|(_, k, _)| *k == key) {
            return Err(err(format!("`{key}` given twice; allowed: each key once")));
        }
        fields.push((i + 1, key, value.trim()));
    }
    let take = |key: &str| fields.iter().find(|(_, k, _)| *k == key).copied();
    let at = |line: usize, key: &str, value: &str, allowed: &str| LoadError::Line {
        path: path.to_path_buf(),
        line,
        message: format!("`{key}`: value {value:?}; allowed: {allowed}"),
    };
    let missing = |key: &str| {
        invalid(
            path,
            key,
            "missing",
            "allowed: a map_server YAML names image, resolution and origin",
        )
    };
    let number = |key: &str, default: Option<f64>, ok: &dyn Fn(f64) -> bool, allowed: &str| {
        match take(key) {
            Some((line, _, v)) => unquote(v)
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && ok(*x))
                .ok_or_else(|| at(line, key, v, allowed)),
            None => default.ok_or_else(|| missing(key)),
        }
    };
    let image = match take("image") {
        Some((line, k, v)) if unquote(v).is_empty() => {
            return Err(at(line, k, v, "the image file's path"));
        }
        Some((_, _, v)) => unquote(v).to_owned(),
        None => return Err(missing("image")),
    };
    let resolution_m = number("resolution", None, &|x| x > 0.0, "a number > 0, m per cell")?;
    let origin = match take("origin") {
        Some((line, k, v)) => {
            let allowed = "[x, y, yaw]: three finite numbers (m, m, rad)";
            let inner = v
                .strip_prefix('[')
                .and_then(|s| s.strip_suffix(']'))
                .ok_or_else(|| at(line, k, v, allowed))?;
            let xs: Vec<f64> = inner
                .split(',')
                .map(|t| {
                    unquote(t.trim())
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                })
                .collect::<Option<_>>()
                .ok_or_else(|| at(line, k, v, allowed))?;
            let [x, y, yaw] = xs[..] else {
                return Err(at(line, k, v, allowed));
            };
            (x, y, yaw)
        }
        None => return Err(missing("origin")),
    };
    let negate = match take("negate") {
        Some((line, k, v)) => match unquote(v).to_ascii_lowercase().as_str() {
            "0" | "false" => false,
            "1" | "true" => true,
            _ => return Err(at(line, k, v, "0 or 1 (false or true)")),
        },
        None => false,
    };
    let unit = |x: f64| (0.0..=1.0).contains(&x);
    let occupied_thresh = number(
        "occupied_thresh",
        Some(0.65),
        &unit,
        "a probability in [0, 1]",
    )?;
    let free_thresh = number("free_thresh", Some(0.196), &unit, "a probability in [0, 1]")?;
    if free_thresh > occupied_thresh {
        let (line, k, v) = take("free_thresh")
            .or(take("occupied_thresh"))
            .unwrap_or((0, "", ""));
        return Err(at(
            line,
            k,
            v,
            &format!("free_thresh ≤ occupied_thresh ({free_thresh} > {occupied_thresh})"),
        ));
    }
    let mode = match take("mode") {
        Some((line, k, v)) => match unquote(v) {
            "trinary" => Mode::Trinary,
            "scale" => Mode::Scale,
            "raw" => Mode::Raw,
            _ => return Err(at(line, k, v, "trinary, scale or raw")),
        },
        None => Mode::Trinary,
    };
    let ignored = fields
        .iter()
        .filter(|(_, k, _)| !KNOWN.contains(k))
        .map(|&(line, k, _)| (line, k.to_owned()))
        .collect();
    Ok(MapMeta {
        image,
        resolution_m,
        origin,
        negate,
        occupied_thresh,
        free_thresh,
        mode,
        ignored,
    })
}

/// A pixel's occupancy by map_server's rules: `Some(true)` occupied, `Some(false)` free,
/// `None` unknown.
pub fn occupancy(meta: &MapMeta, gray: f64, opaque: bool) -> Option<bool> {
    let p = match meta.mode {
        Mode::Raw => {
            let percent = gray.round();
            if percent > 100.0 {
                return None;
            }
            percent / 100.0
        }
        Mode::Scale if !opaque => return None,
        Mode::Trinary | Mode::Scale if meta.negate => gray / 255.0,
        Mode::Trinary | Mode::Scale => (255.0 - gray) / 255.0,
    };
    if p > meta.occupied_thresh {
        Some(true)
    } else if p < meta.free_thresh {
        Some(false)
    } else {
        None
    }
}

/// Reads `MAP.yaml` and its image and imports them.
pub fn import_ros_map(yaml: &Path, options: &RosMapOptions) -> Result<Imported, LoadError> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|source| LoadError::Read {
            path: p.to_path_buf(),
            source,
        })
    };
    let bytes = read(yaml)?;
    let meta = parse_map_yaml(yaml, crate::error::utf8_text(yaml, &bytes, "a map YAML")?)?;
    let image_path: PathBuf = yaml
        .parent()
        .map_or_else(|| PathBuf::from(&meta.image), |d| d.join(&meta.image));
    let raster = decode_image(&image_path, &read(&image_path)?)?;
    let mut imported = map_to_world(yaml, &meta, &raster, options)?;
    imported.inputs = vec![yaml.to_path_buf(), image_path];
    Ok(imported)
}

/// A parsed map and its decoded image as a world; `yaml` names the map in errors.
pub fn map_to_world(
    yaml: &Path,
    meta: &MapMeta,
    raster: &Raster,
    options: &RosMapOptions,
) -> Result<Imported, LoadError> {
    let (w, h) = (raster.width, raster.height);
    if raster.gray.len() != w * h || raster.opaque.len() != w * h {
        return Err(invalid(
            yaml,
            "image",
            format!("{w} × {h} pixels with {} grey levels", raster.gray.len()),
            "allowed: one grey level and one opacity per pixel",
        ));
    }
    let cells: Vec<Option<bool>> = (0..w * h)
        .map(|i| occupancy(meta, raster.gray[i], raster.opaque[i]))
        .collect();
    // Crop to the bounding box of known cells (image columns c0..=c1, rows r0..=r1).
    let known = |i: usize| cells[i].is_some();
    let mut rows = (0..h).filter(|&r| (0..w).any(|c| known(r * w + c)));
    let mut cols = (0..w).filter(|&c| (0..h).any(|r| known(r * w + c)));
    let (Some(r0), Some(c0)) = (rows.next(), cols.next()) else {
        return Err(invalid(
            yaml,
            "image",
            format!("{w} × {h} pixels, every one unknown"),
            "allowed: an image with free or occupied cells under the thresholds and mode",
        ));
    };
    let (r1, c1) = (
        rows.next_back().unwrap_or(r0),
        cols.next_back().unwrap_or(c0),
    );
    let (cw, ch) = (c1 - c0 + 1, r1 - r0 + 1);
    let mut grid = Grid::new(cw, ch);
    for j in 0..ch {
        for c in 0..cw {
            let cell = cells[(r1 - j) * w + c0 + c];
            grid.set(c, j, cell.unwrap_or(options.unknown == UnknownAs::Occupied));
        }
    }
    let specks = grid.drop_specks(options.min_speck_cells);
    let loops = grid.trace();
    // The importer's frame: the image's axes, metres from its lower-left corner.
    let res = meta.resolution_m;
    let lo = (c0 as f64 * res, (h - 1 - r1) as f64 * res);
    let hi = (lo.0 + cw as f64 * res, lo.1 + ch as f64 * res);
    let (ox, oy, yaw) = meta.origin;
    let to_map = |(x, y): Xy| {
        let (s, c) = yaw.sin_cos();
        (ox + c * x - s * y, oy + s * x + c * y)
    };
    let material_at = |p: Xy| {
        let (x, y) = to_map(p);
        options
            .regions
            .iter()
            .find(|r| (r.lo.0..=r.hi.0).contains(&x) && (r.lo.1..=r.hi.1).contains(&y))
            .map_or(options.material, |r| r.material)
    };
    let mut plan = Plan::default();
    for outline in &loops {
        let pts: Vec<Xy> = outline
            .iter()
            .map(|&(x, y)| (lo.0 + x as f64 * res, lo.1 + y as f64 * res))
            .collect();
        let pts = simplify_closed(&pts, res);
        for (i, &a) in pts.iter().enumerate() {
            let b = pts[(i + 1) % pts.len()];
            let material = material_at((f64::midpoint(a.0, b.0), f64::midpoint(a.1, b.1)));
            plan.pieces.push((Piece::Wall(a, b), material));
        }
    }
    let m = options.margin_m;
    let shift = (lo.0 - m, lo.1 - m);
    let frame = if yaw == 0.0 {
        let (dx, dy) = to_map(shift);
        format!(
            "map frame (X, Y) = (x {}, y {}) for a world point (x, y), m",
            plus(dx),
            plus(dy)
        )
    } else {
        format!(
            "map frame (X, Y) = ({ox}, {oy}) + R({yaw} rad)·(x {}, y {}) for a world point (x, y), m; the world keeps the image's axes",
            plus(shift.0),
            plus(shift.1)
        )
    };
    let name = yaml.display();
    let header = vec![
        format!("Imported by `feel import ros-map` from {name}."),
        frame.clone(),
        format!(
            "{} × {} cells of {res} m cropped to the known {cw} × {ch} from column {c0}, row {r0} (top); margin {m} m",
            w, h
        ),
    ];
    let mut notes = header[1..].to_vec();
    notes.push(format!(
        "{} outline(s) as {} wall(s); {specks} speck(s) under {} cells dropped; unknown cells {}; mode {:?}, negate {}",
        loops.len(),
        plan.pieces.len(),
        options.min_speck_cells,
        match options.unknown {
            UnknownAs::Occupied => "occupied",
            UnknownAs::Free => "free",
        },
        meta.mode,
        u8::from(meta.negate)
    ));
    notes.extend(
        meta.ignored
            .iter()
            .map(|(line, k)| format!("{name}:{line}: key `{k}` ignored")),
    );
    let ron = plan.to_world(
        yaml,
        &header,
        &format!("imported from the ROS map {name}"),
        (lo, hi),
        m,
    )?;
    Ok(Imported {
        ron,
        notes,
        specks_dropped: specks,
        inputs: Vec::new(),
    })
}
