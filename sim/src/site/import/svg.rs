//! `feel import svg PLAN.svg`: a drawn floor plan to a world (docs/sites.md).
//!
//! What becomes what: `line`, `polyline` and `path` (straight segments only: M, L, H, V, Z,
//! absolute and relative) become walls; `rect` and `polygon` become solid polygons when
//! filled (the SVG default) and convex, their outlines as walls otherwise (`fill="none"`, or
//! concave); `circle` becomes a solid circle. Transforms (`matrix`, `translate`, `scale`,
//! `rotate`, `skewX`, `skewY`) of the element and its groups are applied. Curves (C, S, Q,
//! T, A) are an error naming the element and the command: flattening would invent geometry
//! at a tolerance the plan never stated; flatten them in the drawing program. Elements that
//! draw nothing a vehicle meets (`text`, `image`, `use`, `ellipse`, …) are skipped and listed.
//! Elements in `defs`, `symbol`, `clipPath`, `mask`, `pattern`, `marker`, and those with
//! `display: none` are not drawn, so not imported.
//!
//! Scale: `--scale` metres per user unit, else the root's `width` with a unit (mm, cm, m,
//! in, pt, pc) divided by the `viewBox` width (without a viewBox a user unit is a CSS px,
//! 1/96 in). Materials: the first `--material-map` entry whose key is one of the element's
//! or its groups' classes, or its stroke colour (its fill colour when it has no stroke),
//! else `--material`.

use std::path::Path;
use std::str::FromStr;

use super::{Imported, Piece, Plan, plus};
use crate::error::{LoadError, invalid};
use crate::site::spec::{MaterialSpec, Xy};

/// Key (a class, or a colour such as `#ff0000`) to material, in the order given.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MaterialMap(pub Vec<(String, MaterialSpec)>);

impl FromStr for MaterialMap {
    type Err = String;

    /// `KEY=Material,KEY=Material`: keys are classes or colours (`#f00`, `#ff0000`, `red`).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        s.split(',')
            .filter(|e| !e.trim().is_empty())
            .map(|entry| {
                let (key, material) = entry.split_once('=').ok_or_else(|| {
                    format!("`{entry}`; allowed: KEY=Material (a class or a colour)")
                })?;
                Ok((normalize_colour(key), material.parse()?))
            })
            .collect::<Result<_, String>>()
            .map(MaterialMap)
    }
}

/// How to import a drawing (the command line's options).
#[derive(Clone, Debug, PartialEq)]
pub struct SvgOptions {
    /// Metres per user unit (`--scale`); `None`: from the root's width and viewBox.
    pub scale_m_per_unit: Option<f64>,
    /// Material of what the map does not name (`--material`, default Concrete).
    pub material: MaterialSpec,
    /// Classes and colours to materials (`--material-map`).
    pub material_map: MaterialMap,
    /// Free floor around the drawing's bounding box, m (default 0.5).
    pub margin_m: f64,
}

impl Default for SvgOptions {
    fn default() -> Self {
        Self {
            scale_m_per_unit: None,
            material: MaterialSpec::Concrete,
            material_map: MaterialMap::default(),
            margin_m: 0.5,
        }
    }
}

/// A 2D affine map [a b c d e f]: (x, y) → (a x + c y + e, b x + d y + f), as SVG writes it.
type Affine = [f64; 6];

const IDENTITY: Affine = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];

/// `m ∘ n`: n first, then m.
fn compose(m: &Affine, n: &Affine) -> Affine {
    [
        m[0] * n[0] + m[2] * n[1],
        m[1] * n[0] + m[3] * n[1],
        m[0] * n[2] + m[2] * n[3],
        m[1] * n[2] + m[3] * n[3],
        m[0] * n[4] + m[2] * n[5] + m[4],
        m[1] * n[4] + m[3] * n[5] + m[5],
    ]
}

fn apply(m: &Affine, (x, y): Xy) -> Xy {
    (m[0] * x + m[2] * y + m[4], m[1] * x + m[3] * y + m[5])
}

/// Lower case; `#abc` spelled `#aabbcc`.
fn normalize_colour(s: &str) -> String {
    let s = s.trim().to_ascii_lowercase();
    match s.strip_prefix('#') {
        Some(h) if h.len() == 3 && h.chars().all(|c| c.is_ascii_hexdigit()) => h
            .chars()
            .flat_map(|c| [c, c])
            .fold(String::from("#"), |mut out, c| {
                out.push(c);
                out
            }),
        _ => s,
    }
}

/// A scanner over SVG number lists and path data: numbers separated by white space and
/// commas, or by nothing where the next sign or point starts a new number (`1-2.5.5`).
struct Scanner<'a> {
    s: &'a [u8],
    pos: usize,
}

impl Scanner<'_> {
    fn skip_separators(&mut self) {
        while self
            .s
            .get(self.pos)
            .is_some_and(|b| b.is_ascii_whitespace() || *b == b',')
        {
            self.pos += 1;
        }
    }

    fn at_end(&mut self) -> bool {
        self.skip_separators();
        self.pos >= self.s.len()
    }

    /// The rest from the current position, for errors.
    fn rest(&self) -> String {
        let tail = String::from_utf8_lossy(self.s.get(self.pos..).unwrap_or_default());
        tail.chars().take(16).collect()
    }

    /// The next number, or `None` (position unchanged) when none starts here.
    fn number(&mut self) -> Option<f64> {
        self.skip_separators();
        let start = self.pos;
        let digits = |sc: &mut Self| {
            let from = sc.pos;
            while sc.s.get(sc.pos).is_some_and(u8::is_ascii_digit) {
                sc.pos += 1;
            }
            sc.pos > from
        };
        if matches!(self.s.get(self.pos), Some(b'+' | b'-')) {
            self.pos += 1;
        }
        let mut any = digits(self);
        if self.s.get(self.pos) == Some(&b'.') {
            self.pos += 1;
            any |= digits(self);
        }
        if !any {
            self.pos = start;
            return None;
        }
        if matches!(self.s.get(self.pos), Some(b'e' | b'E')) {
            let mark = self.pos;
            self.pos += 1;
            if matches!(self.s.get(self.pos), Some(b'+' | b'-')) {
                self.pos += 1;
            }
            if !digits(self) {
                self.pos = mark;
            }
        }
        let text = std::str::from_utf8(&self.s[start..self.pos]).ok()?;
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Some(v),
            _ => {
                self.pos = start;
                None
            }
        }
    }
}

/// The element being read, for errors.
struct Ctx<'a, 'input> {
    path: &'a Path,
    node: roxmltree::Node<'a, 'input>,
}

impl Ctx<'_, '_> {
    fn error(&self, message: impl Into<String>) -> LoadError {
        let id = self
            .node
            .attribute("id")
            .map(|id| format!(" id=\"{id}\""))
            .unwrap_or_default();
        LoadError::Element {
            path: self.path.to_path_buf(),
            line: self
                .node
                .document()
                .text_pos_at(self.node.range().start)
                .row,
            element: format!("<{}{id}>", self.node.tag_name().name()),
            message: message.into(),
        }
    }

    fn bad_value(&self, attr: &str, value: &str, allowed: &str) -> LoadError {
        self.error(format!(
            "attribute `{attr}`: value \"{value}\"; allowed: {allowed}"
        ))
    }

    /// A length attribute in user units (`px` or no unit; mm, cm, in, pt, pc converted at
    /// 96 px to the inch); `default` when absent.
    fn length(&self, attr: &str, default: Option<f64>) -> Result<f64, LoadError> {
        let Some(text) = self.node.attribute(attr) else {
            return default.ok_or_else(|| self.error(format!("attribute `{attr}` is missing")));
        };
        let mut sc = Scanner {
            s: text.trim().as_bytes(),
            pos: 0,
        };
        let allowed = "a number, optionally with px, mm, cm, in, pt or pc";
        let v = sc
            .number()
            .ok_or_else(|| self.bad_value(attr, text, allowed))?;
        let unit = text.trim()[sc.pos..].trim();
        let px = px_per_unit(unit).ok_or_else(|| self.bad_value(attr, text, allowed))?;
        Ok(v * px)
    }

    /// A list of numbers (`points`, `viewBox`).
    fn numbers(&self, attr: &str) -> Result<Vec<f64>, LoadError> {
        let text = self.node.attribute(attr).unwrap_or_default();
        let mut sc = Scanner {
            s: text.as_bytes(),
            pos: 0,
        };
        let mut out = Vec::new();
        while !sc.at_end() {
            let v = sc.number().ok_or_else(|| {
                self.bad_value(
                    attr,
                    text,
                    &format!("numbers; cannot read \"{}\"", sc.rest()),
                )
            })?;
            out.push(v);
        }
        Ok(out)
    }

    /// A presentation property: from `style`, else the attribute; `None` when neither.
    fn property(&self, name: &str) -> Option<String> {
        let from_style = self.node.attribute("style").and_then(|style| {
            style.split(';').find_map(|decl| {
                let (k, v) = decl.split_once(':')?;
                (k.trim() == name).then(|| v.trim().to_owned())
            })
        });
        from_style.or_else(|| self.node.attribute(name).map(|v| v.trim().to_owned()))
    }

    /// The element's transform composed after its parent's.
    fn transform(&self, parent: &Affine) -> Result<Affine, LoadError> {
        let Some(text) = self.node.attribute("transform") else {
            return Ok(*parent);
        };
        let mut m = *parent;
        let mut rest = text.trim();
        while !rest.is_empty() {
            let bad = |why: &str| self.bad_value("transform", text, why);
            let open = rest
                .find('(')
                .ok_or_else(|| bad("a list of name(numbers)"))?;
            let close = rest.find(')').ok_or_else(|| bad("a closing `)`"))?;
            if close < open {
                return Err(bad("a list of name(numbers)"));
            }
            let name = rest[..open].trim();
            let mut sc = Scanner {
                s: &rest.as_bytes()[open + 1..close],
                pos: 0,
            };
            let mut args = Vec::new();
            while !sc.at_end() {
                args.push(
                    sc.number()
                        .ok_or_else(|| bad("numbers in the parentheses"))?,
                );
            }
            let t = match (name, args[..].len()) {
                ("matrix", 6) => [args[0], args[1], args[2], args[3], args[4], args[5]],
                ("translate", 1) => [1.0, 0.0, 0.0, 1.0, args[0], 0.0],
                ("translate", 2) => [1.0, 0.0, 0.0, 1.0, args[0], args[1]],
                ("scale", 1) => [args[0], 0.0, 0.0, args[0], 0.0, 0.0],
                ("scale", 2) => [args[0], 0.0, 0.0, args[1], 0.0, 0.0],
                ("rotate", 1 | 3) => {
                    let (s, c) = args[0].to_radians().sin_cos();
                    let (cx, cy) = if args.len() == 3 {
                        (args[1], args[2])
                    } else {
                        (0.0, 0.0)
                    };
                    // Rotation about (cx, cy): translate(c) rotate translate(−c).
                    [c, s, -s, c, cx - c * cx + s * cy, cy - s * cx - c * cy]
                }
                ("skewX", 1) => [1.0, 0.0, args[0].to_radians().tan(), 1.0, 0.0, 0.0],
                ("skewY", 1) => [1.0, args[0].to_radians().tan(), 0.0, 1.0, 0.0, 0.0],
                _ => {
                    return Err(bad(
                        "matrix(6 numbers), translate(1 or 2), scale(1 or 2), rotate(1 or 3), skewX(1), skewY(1)",
                    ));
                }
            };
            m = compose(&m, &t);
            rest = rest[close + 1..].trim_start_matches(|c: char| c.is_whitespace() || c == ',');
        }
        if m.iter().all(|v| v.is_finite()) {
            Ok(m)
        } else {
            Err(self.bad_value("transform", text, "finite numbers"))
        }
    }
}

/// CSS px per unit (96 px to the inch); `None` for units a length cannot have here.
fn px_per_unit(unit: &str) -> Option<f64> {
    Some(match unit {
        "" | "px" => 1.0,
        "mm" => 96.0 / 25.4,
        "cm" => 96.0 / 2.54,
        "in" => 96.0,
        "pt" => 96.0 / 72.0,
        "pc" => 16.0,
        _ => return None,
    })
}

/// Metres per unit of a document's physical length units.
fn metres_per_unit(unit: &str) -> Option<f64> {
    Some(match unit {
        "mm" => 0.001,
        "cm" => 0.01,
        "m" => 1.0,
        "in" => 0.0254,
        "pt" => 0.0254 / 72.0,
        "pc" => 0.0254 / 6.0,
        _ => return None,
    })
}

/// Metres per user unit from the root's `width` and `viewBox`, and how it was found.
fn document_scale(root: &Ctx) -> Result<(f64, String), LoadError> {
    let no_unit = || {
        root.error(
            "no scale: the root's `width` has no physical unit (mm, cm, m, in, pt, pc); give --scale M_PER_UNIT",
        )
    };
    let text = root.node.attribute("width").ok_or_else(no_unit)?;
    let mut sc = Scanner {
        s: text.trim().as_bytes(),
        pos: 0,
    };
    let v = sc
        .number()
        .filter(|v| *v > 0.0)
        .ok_or_else(|| root.bad_value("width", text, "a length > 0 with a unit"))?;
    let per = metres_per_unit(text.trim()[sc.pos..].trim()).ok_or_else(no_unit)?;
    let width_m = v * per;
    if root.node.attribute("viewBox").is_none() {
        return Ok((
            0.0254 / 96.0,
            format!("width {text} and no viewBox: a user unit is a CSS px, 1/96 in"),
        ));
    }
    let vb = root.numbers("viewBox")?;
    match vb[..] {
        [_, _, w, _] if w > 0.0 => {
            Ok((width_m / w, format!("width {text} over viewBox width {w}")))
        }
        _ => Err(root.bad_value(
            "viewBox",
            root.node.attribute("viewBox").unwrap_or_default(),
            "four numbers, min-x min-y width height, width > 0",
        )),
    }
}

/// Elements that draw nothing on the floor, or whose content is not drawn where it stands.
const NOT_DRAWN: [&str; 16] = [
    "defs",
    "symbol",
    "clipPath",
    "mask",
    "pattern",
    "marker",
    "title",
    "desc",
    "metadata",
    "style",
    "script",
    "linearGradient",
    "radialGradient",
    "filter",
    "foreignObject",
    "font",
];

/// What groups pass on to their children.
#[derive(Clone)]
struct Inherited {
    transform: Affine,
    stroke: Option<String>,
    fill: Option<String>,
    classes: Vec<String>,
}

/// The walk over the document.
struct Walker<'a> {
    path: &'a Path,
    options: &'a SvgOptions,
    /// Metres per user unit.
    scale: f64,
    plan: Plan,
    skipped: Vec<String>,
    ellipses: usize,
}

const MAX_DEPTH: usize = 256;

impl Walker<'_> {
    /// Importer frame (m, y up) of a user-space point under `m`.
    fn to_plan(&self, m: &Affine, p: Xy) -> Xy {
        let (x, y) = apply(m, p);
        (x * self.scale, -y * self.scale)
    }

    fn material(&self, state: &Inherited) -> MaterialSpec {
        let colour = state
            .stroke
            .as_deref()
            .filter(|s| *s != "none")
            .or(state.fill.as_deref())
            .map(normalize_colour);
        self.options
            .material_map
            .0
            .iter()
            .find(|(key, _)| state.classes.contains(key) || colour.as_ref() == Some(key))
            .map_or(self.options.material, |(_, m)| *m)
    }

    fn walls(&mut self, points: &[Xy], closed: bool, material: MaterialSpec) {
        let n = points.len();
        let edges = if closed && n > 2 {
            n
        } else {
            n.saturating_sub(1)
        };
        for i in 0..edges {
            self.plan
                .pieces
                .push((Piece::Wall(points[i], points[(i + 1) % n]), material));
        }
    }

    /// A closed outline: a solid polygon when filled, walls when not.
    fn outline(&mut self, points: Vec<Xy>, filled: bool, material: MaterialSpec) {
        if filled && points.len() >= 3 {
            self.plan.pieces.push((Piece::Polygon(points), material));
        } else {
            self.walls(&points, true, material);
        }
    }

    fn walk(
        &mut self,
        node: roxmltree::Node,
        parent: &Inherited,
        depth: usize,
    ) -> Result<(), LoadError> {
        let ctx = Ctx {
            path: self.path,
            node,
        };
        if depth > MAX_DEPTH {
            return Err(ctx.error(format!("nested deeper than {MAX_DEPTH} levels")));
        }
        let svg_ns = matches!(
            node.tag_name().namespace(),
            None | Some("http://www.w3.org/2000/svg")
        );
        let name = node.tag_name().name();
        if !svg_ns
            || NOT_DRAWN.contains(&name)
            || ctx.property("display").as_deref() == Some("none")
        {
            return Ok(());
        }
        let mut state = parent.clone();
        state.transform = ctx.transform(&parent.transform)?;
        if let Some(s) = ctx.property("stroke") {
            state.stroke = Some(s);
        }
        if let Some(f) = ctx.property("fill") {
            state.fill = Some(f);
        }
        let mut own: Vec<String> = node
            .attribute("class")
            .unwrap_or_default()
            .split_whitespace()
            .map(str::to_owned)
            .collect();
        own.append(&mut state.classes);
        state.classes = own;
        let m = state.transform;
        let material = self.material(&state);
        let filled = state.fill.as_deref() != Some("none");
        match name {
            "svg" | "g" | "a" | "switch" => {
                if name == "svg" && depth > 0 {
                    // A nested svg: its x, y place it; its own viewBox is not applied.
                    let (x, y) = (ctx.length("x", Some(0.0))?, ctx.length("y", Some(0.0))?);
                    state.transform = compose(&m, &[1.0, 0.0, 0.0, 1.0, x, y]);
                }
                for child in node.children().filter(roxmltree::Node::is_element) {
                    self.walk(child, &state, depth + 1)?;
                }
            }
            "line" => {
                let a = (ctx.length("x1", Some(0.0))?, ctx.length("y1", Some(0.0))?);
                let b = (ctx.length("x2", Some(0.0))?, ctx.length("y2", Some(0.0))?);
                let pts = [self.to_plan(&m, a), self.to_plan(&m, b)];
                self.walls(&pts, false, material);
            }
            "polyline" | "polygon" => {
                let v = ctx.numbers("points")?;
                if v.len() % 2 == 1 || v.len() < 4 {
                    return Err(ctx.bad_value(
                        "points",
                        node.attribute("points").unwrap_or_default(),
                        "at least two x,y pairs",
                    ));
                }
                let pts: Vec<Xy> = v
                    .chunks_exact(2)
                    .map(|p| self.to_plan(&m, (p[0], p[1])))
                    .collect();
                if name == "polygon" {
                    self.outline(pts, filled, material);
                } else {
                    self.walls(&pts, false, material);
                }
            }
            "rect" => {
                let (x, y) = (ctx.length("x", Some(0.0))?, ctx.length("y", Some(0.0))?);
                let (w, h) = (ctx.length("width", None)?, ctx.length("height", None)?);
                if !(w > 0.0 && h > 0.0) {
                    return Err(ctx.error(format!(
                        "width {w}, height {h}; allowed: both > 0 (a rectangle with an area)"
                    )));
                }
                let corners = [(x, y), (x + w, y), (x + w, y + h), (x, y + h)];
                let pts = corners.iter().map(|&p| self.to_plan(&m, p)).collect();
                self.outline(pts, filled, material);
            }
            "circle" => {
                let c = (ctx.length("cx", Some(0.0))?, ctx.length("cy", Some(0.0))?);
                let r = ctx.length("r", None)?;
                let (a, b, cc, d) = (m[0], m[1], m[2], m[3]);
                let (sx, sy) = (a.hypot(b), cc.hypot(d));
                let similar = (sx - sy).abs() <= 1e-9 * sx.max(sy)
                    && (a * cc + b * d).abs() <= 1e-9 * sx * sy;
                if r.is_nan() || r <= 0.0 || !similar || sx == 0.0 {
                    return Err(ctx.error(format!(
                        "r {r} under transform {m:?}; allowed: r > 0 and a transform that keeps circles round (no skew, equal scales)"
                    )));
                }
                let centre = self.to_plan(&m, c);
                self.plan
                    .pieces
                    .push((Piece::Circle(centre, r * sx * self.scale), material));
            }
            "path" => {
                for (points, closed) in path_data(&ctx)? {
                    let pts: Vec<Xy> = points.iter().map(|&p| self.to_plan(&m, p)).collect();
                    self.walls(&pts, closed, material);
                }
            }
            _ => {
                let id = node
                    .attribute("id")
                    .map(|id| format!(" id=\"{id}\""))
                    .unwrap_or_default();
                self.skipped.push(format!("<{name}{id}>"));
                if name == "ellipse" {
                    self.ellipses += 1;
                }
            }
        }
        Ok(())
    }
}

/// A path's subpaths (points in user units, closed or not); curves are an error naming the
/// command.
fn path_data(ctx: &Ctx) -> Result<Vec<(Vec<Xy>, bool)>, LoadError> {
    let text = ctx.node.attribute("d").unwrap_or_default();
    let mut sc = Scanner {
        s: text.as_bytes(),
        pos: 0,
    };
    let mut subpaths: Vec<(Vec<Xy>, bool)> = Vec::new();
    let mut current = (0.0, 0.0);
    let mut command: Option<u8> = None;
    while !sc.at_end() {
        let b = sc.s[sc.pos];
        if b.is_ascii_alphabetic() {
            sc.pos += 1;
            command = Some(b);
        } else if command.is_none() {
            return Err(ctx.bad_value("d", text, "path data starting with M or m"));
        }
        let Some(cmd) = command else { break };
        let relative = cmd.is_ascii_lowercase();
        let base = if relative { current } else { (0.0, 0.0) };
        let mut num = |what: &str| {
            sc.number().ok_or_else(|| {
                ctx.bad_value(
                    "d",
                    text,
                    &format!("a number ({what} of {}) at \"{}\"", cmd as char, sc.rest()),
                )
            })
        };
        match cmd.to_ascii_uppercase() {
            b'M' | b'L' => {
                let p = (base.0 + num("x")?, base.1 + num("y")?);
                if cmd.eq_ignore_ascii_case(&b'M') {
                    subpaths.push((vec![p], false));
                    // Pairs after a moveto are linetos of the same kind.
                    command = Some(if relative { b'l' } else { b'L' });
                } else {
                    push_point(&mut subpaths, current, p);
                }
                current = p;
            }
            b'H' => {
                let p = (base.0 + num("x")?, current.1);
                push_point(&mut subpaths, current, p);
                current = p;
            }
            b'V' => {
                let p = (current.0, base.1 + num("y")?);
                push_point(&mut subpaths, current, p);
                current = p;
            }
            b'Z' => {
                if let Some(last) = subpaths.last_mut() {
                    last.1 = true;
                    current = last.0[0];
                }
                // A new subpath starts here unless a moveto follows.
                command = None;
                if !sc.at_end() && !sc.s[sc.pos].is_ascii_alphabetic() {
                    return Err(ctx.bad_value("d", text, "a command after Z"));
                }
            }
            other => {
                let allowed = if b"CSQTA".contains(&other) {
                    "straight segments only (M, L, H, V, Z): flatten curves in the drawing program"
                } else {
                    "path commands M, L, H, V, Z (absolute or relative)"
                };
                return Err(ctx.error(format!(
                    "attribute `d`: command `{}`; allowed: {allowed}",
                    cmd as char
                )));
            }
        }
    }
    Ok(subpaths
        .into_iter()
        .filter(|(pts, _)| pts.len() >= 2)
        .collect())
}

/// Adds `p` to the open subpath, starting one at `current` when a Z closed the last.
fn push_point(subpaths: &mut Vec<(Vec<Xy>, bool)>, current: Xy, p: Xy) {
    match subpaths.last_mut() {
        Some((pts, false)) => pts.push(p),
        _ => subpaths.push((vec![current, p], false)),
    }
}

/// Reads an SVG file and imports it.
pub fn import_svg(path: &Path, options: &SvgOptions) -> Result<Imported, LoadError> {
    let bytes = std::fs::read(path).map_err(|source| LoadError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let text = crate::error::utf8_text(path, &bytes, "an SVG document")?;
    let mut imported = svg_to_world(path, text, options)?;
    imported.inputs = vec![path.to_path_buf()];
    Ok(imported)
}

/// An SVG document's text as a world; `path` names it in errors.
pub fn svg_to_world(path: &Path, text: &str, options: &SvgOptions) -> Result<Imported, LoadError> {
    let parse = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..roxmltree::ParsingOptions::default()
    };
    let doc =
        roxmltree::Document::parse_with_options(text, parse).map_err(|e| LoadError::Line {
            path: path.to_path_buf(),
            line: e.pos().row as usize,
            message: format!("not well-formed XML: {e}"),
        })?;
    let root = doc.root_element();
    let ctx = Ctx { path, node: root };
    if root.tag_name().name() != "svg" {
        return Err(ctx.error("the root element is not <svg>"));
    }
    let (scale, how) = match options.scale_m_per_unit {
        Some(s) if s.is_finite() && s > 0.0 => (s, "--scale".to_owned()),
        Some(s) => {
            return Err(invalid(
                path,
                "--scale",
                s,
                "allowed: a finite number > 0, m per user unit",
            ));
        }
        None => document_scale(&ctx)?,
    };
    let mut walker = Walker {
        path,
        options,
        scale,
        plan: Plan::default(),
        skipped: Vec::new(),
        ellipses: 0,
    };
    let top = Inherited {
        transform: IDENTITY,
        stroke: None,
        fill: None,
        classes: Vec::new(),
    };
    walker.walk(root, &top, 0)?;
    let bounds = walker.plan.bounds().ok_or_else(|| {
        invalid(
            path,
            "svg",
            "no line, polyline, polygon, rect, circle or path",
            "allowed: a drawing with at least one of them",
        )
    })?;
    let m = options.margin_m;
    let (lo, _) = bounds;
    let frame = format!(
        "world (x, y) = ({scale} · u {}, −{scale} · v {}) m for a user-space point (u, v) after transforms; {scale} m per unit ({how})",
        plus(m - lo.0),
        plus(m - lo.1)
    );
    let header = vec![
        format!("Imported by `feel import svg` from {}.", path.display()),
        frame.clone(),
    ];
    let mut notes = vec![frame];
    if !walker.skipped.is_empty() {
        notes.push(format!(
            "skipped (nothing a vehicle meets, or not supported): {}{}",
            walker.skipped.join(", "),
            if walker.ellipses > 0 {
                "; draw ellipses as paths of straight segments"
            } else {
                ""
            }
        ));
    }
    let ron = walker.plan.to_world(
        path,
        &header,
        &format!("imported from the drawing {}", path.display()),
        bounds,
        m,
    )?;
    Ok(Imported {
        ron,
        notes,
        specks_dropped: 0,
        inputs: Vec::new(),
    })
}
