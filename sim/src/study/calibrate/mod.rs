//! `feel calibrate`: the sensor models' parameters fitted from captures of the real parts,
//! each with its uncertainty, and a parameter file scenarios can name.
//!
//! - [`imu`]: a static MPU6050 log → Allan deviation (IEEE Std 952): noise densities, bias
//!   instability (the model's Gauss–Markov process), turn-on biases; an Allan plot.
//! - [`uwb`]: static DWM1001 logs at surveyed distances → LOS σ and per-anchor bias.
//! - [`radar`]: a static AWR1843 capture → points per frame, SNR, Doppler noise at rest, the
//!   range and Doppler bins; a moving one with ground truth → the ego-velocity error of the
//!   sensors' own estimator.
//!
//! Every figure is an [`Estimate`] with its 1σ uncertainty; what a capture cannot determine
//! is listed in [`Calibration::undetermined`]. [`params_ron`] writes the determined model
//! fields as `(imu: (…), uwb: (…), radar: (…))`, a comment above each with its uncertainty
//! and source; [`merge_params_ron`] puts one sensor's fields into an existing file, keeping the
//! fields, sections and comments it does not determine.
//! Method and limits: docs/replay.md, "Calibrating from a capture".

pub mod allan;
pub mod imu;
pub mod radar;
pub mod uwb;

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::error::{skip_blank, skip_literal};
use crate::scenario::overlay::Node;

/// A measured figure and its 1σ uncertainty, in the figure's units.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Value.
    pub value: f64,
    /// 1σ uncertainty (standard error).
    pub sigma: f64,
}

impl Estimate {
    /// `value ± sigma`.
    pub fn new(value: f64, sigma: f64) -> Self {
        Self { value, sigma }
    }

    /// Both scaled by `k` (a unit conversion).
    #[must_use]
    pub fn scaled(self, k: f64) -> Self {
        Self::new(self.value * k, self.sigma * k.abs())
    }

    /// The inverse-variance weighted mean of `estimates`; its σ is widened by the Birge
    /// ratio √(χ²/(n − 1)) when they scatter more than their σ say. `None` for none.
    pub fn combine(estimates: &[Estimate]) -> Option<Estimate> {
        match estimates {
            [] => None,
            [one] => Some(*one),
            _ => {
                let w: Vec<f64> = estimates.iter().map(|e| e.sigma.powi(-2)).collect();
                let sw: f64 = w.iter().sum();
                if !sw.is_finite() || sw <= 0.0 {
                    return None;
                }
                let mean = estimates
                    .iter()
                    .zip(&w)
                    .map(|(e, w)| e.value * w)
                    .sum::<f64>()
                    / sw;
                let chi2: f64 = estimates
                    .iter()
                    .zip(&w)
                    .map(|(e, w)| w * (e.value - mean).powi(2))
                    .sum();
                let birge = (chi2 / (estimates.len() - 1) as f64).max(1.0).sqrt();
                Some(Estimate::new(mean, birge / sw.sqrt()))
            }
        }
    }

    /// `value ± sigma` with the decimals two significant digits of σ need.
    pub fn text(&self) -> String {
        let d = decimals(self.sigma);
        format!("{:.d$} ± {:.d$}", self.value, self.sigma)
    }
}

/// Decimals that show two significant digits of `sigma` (at most 9).
fn decimals(sigma: f64) -> usize {
    if sigma.is_finite() && sigma > 0.0 {
        (1.0 - sigma.log10().floor()).clamp(0.0, 9.0) as usize
    } else {
        4
    }
}

/// One figure of a report.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Figure {
    /// What it is (`"gz noise density"`).
    pub name: String,
    /// Value and 1σ uncertainty.
    pub estimate: Estimate,
    /// Unit (`"°/s/√Hz"`).
    pub unit: &'static str,
    /// The capture (and channel) it came from, and how.
    pub source: String,
}

/// One field of a model's parameters as determined from the captures.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Param {
    /// The Rust field name in the model's parameter struct (`gyro_noise_dps_rthz`).
    pub field: &'static str,
    /// Value (in the field's unit) and 1σ uncertainty.
    pub estimate: Estimate,
    /// The field's unit.
    pub unit: &'static str,
    /// The captures it came from, and how.
    pub source: String,
}

/// What `feel calibrate` determined for one sensor.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Calibration {
    /// The section of the parameter file: `imu`, `uwb` or `radar`.
    pub sensor: &'static str,
    /// The model's parameter struct (`Mpu6050Params`).
    pub model: &'static str,
    /// The captures read.
    pub captures: Vec<String>,
    /// Every measured figure.
    pub figures: Vec<Figure>,
    /// The model fields those figures determine.
    pub params: Vec<Param>,
    /// What the captures could not determine, and why.
    pub undetermined: Vec<String>,
    /// Remarks on the captures (gaps, outliers, gravity).
    pub notes: Vec<String>,
    /// Allan curves (IMU only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub allan: Vec<imu::AxisCurve>,
}

impl Calibration {
    /// An empty calibration of `sensor` (the file's section) and its `model` struct, from the
    /// captures `files`.
    pub fn new<'a>(
        sensor: &'static str,
        model: &'static str,
        files: impl Iterator<Item = &'a std::path::Path>,
    ) -> Self {
        Self {
            sensor,
            model,
            captures: files.map(name_of).collect(),
            figures: Vec::new(),
            params: Vec::new(),
            undetermined: Vec::new(),
            notes: Vec::new(),
            allan: Vec::new(),
        }
    }

    /// The report as text: figures, model fields, what was not determined, notes.
    pub fn text(&self) -> String {
        let mut out = format!(
            "{} calibration from {}\n",
            self.sensor,
            self.captures.join(", ")
        );
        let width = self.figures.iter().map(|f| f.name.len()).max().unwrap_or(0);
        out.push_str("\nmeasured (±1σ):\n");
        for f in &self.figures {
            let _ = writeln!(
                out,
                "  {:<width$}  {} {}   [{}]",
                f.name,
                f.estimate.text(),
                f.unit,
                f.source
            );
        }
        let _ = writeln!(out, "\n{} fields determined:", self.model);
        if self.params.is_empty() {
            out.push_str("  none\n");
        }
        for p in &self.params {
            let _ = writeln!(out, "  {}: {} {}", p.field, p.estimate.text(), p.unit);
        }
        if !self.undetermined.is_empty() {
            out.push_str("\nnot determined by these captures:\n");
            for u in &self.undetermined {
                let _ = writeln!(out, "  - {u}");
            }
        }
        if !self.notes.is_empty() {
            out.push_str("\nnotes:\n");
            for n in &self.notes {
                let _ = writeln!(out, "  - {n}");
            }
        }
        out
    }
}

/// The parameter file of `calibrations`: `(imu: (field: value, …), …)` with the model's Rust
/// field names, only the fields determined, each under a comment with its 1σ uncertainty and
/// source; `command` (the command line) heads the file.
pub fn params_ron(calibrations: &[Calibration], command: &str) -> String {
    let mut out = format!(
        "// {command}\n// Model parameters fitted from captures; fields not listed keep their defaults.\n// Each comment: the 1σ uncertainty, the captures and the method (docs/replay.md).\n(\n"
    );
    for c in calibrations {
        let _ = writeln!(out, "    {}: {},", c.sensor, section_value(c));
    }
    out.push_str(")\n");
    out
}

/// The value of `c`'s section: `(` and, per field determined, a comment with its 1σ and
/// source over `field: value,`, then `)` (indented for a section of the file's root).
fn section_value(c: &Calibration) -> String {
    let mut out = String::from("(\n");
    for p in &c.params {
        let _ = writeln!(
            out,
            "        {}\n        {}: {},",
            param_comment(p),
            p.field,
            param_value(p)
        );
    }
    out.push_str("    )");
    out
}

/// The comment written above a determined field: `// ±σ unit (1σ); source`.
fn param_comment(p: &Param) -> String {
    let d = decimals(p.estimate.sigma).max(1);
    format!(
        "// ±{:.d$} {} (1σ); {}",
        p.estimate.sigma,
        p.unit,
        p.source.replace('\n', " ")
    )
}

/// The value written for a determined field, with the decimals its σ needs.
fn param_value(p: &Param) -> String {
    let d = decimals(p.estimate.sigma).max(1);
    format!("{:.d$}", p.estimate.value)
}

/// Whether `line` is a comment [`param_comment`] wrote (and a new calibration replaces).
fn is_param_comment(line: &str) -> bool {
    let t = line.trim();
    t.starts_with("// ±") && t.contains(" (1σ); ")
}

/// What [`merge_params_ron`] made of an existing parameter file.
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    /// The file's new text.
    pub text: String,
    /// The sensor's section (`imu`).
    pub sensor: &'static str,
    /// Whether the file had no such section, so it was added.
    pub new_section: bool,
    /// Fields of the section that the calibration replaced, each with its value as it was
    /// written.
    pub replaced: Vec<(&'static str, String)>,
    /// Fields the calibration determined that the section did not have, added to it.
    pub added: Vec<&'static str>,
    /// Fields of the section that the calibration does not determine, kept as written.
    pub kept: Vec<String>,
}

impl Merged {
    /// One line on what happened to the section: `imu section: replaced f (was v); added g;
    /// kept as written: h`.
    pub fn summary(&self) -> String {
        if self.new_section {
            return format!(
                "{} section added: {}",
                self.sensor,
                if self.added.is_empty() {
                    "no fields determined".to_owned()
                } else {
                    self.added.join(", ")
                }
            );
        }
        let mut parts = Vec::new();
        if !self.replaced.is_empty() {
            let r: Vec<String> = self
                .replaced
                .iter()
                .map(|(f, was)| format!("{f} (was {was})"))
                .collect();
            parts.push(format!("replaced {}", r.join(", ")));
        }
        if !self.added.is_empty() {
            parts.push(format!("added {}", self.added.join(", ")));
        }
        if !self.kept.is_empty() {
            parts.push(format!("kept as written: {}", self.kept.join(", ")));
        }
        if parts.is_empty() {
            parts.push("no fields determined, nothing changed".into());
        }
        format!("{} section: {}", self.sensor, parts.join("; "))
    }
}

/// `existing` (a parameter file's text) with `calibration`'s fields put in, field by field: in
/// the section of the same name each determined field's value (and the comment a calibration
/// wrote above it) is replaced, a field it lacks is added at the end, and every other field,
/// comment and section is kept as written; a file without the section gets it at the end;
/// `command` is added to the head (once). Errors say why `existing` is not a parameter file
/// `(imu: (…), …)`.
pub fn merge_params_ron(
    existing: &str,
    calibration: &Calibration,
    command: &str,
) -> Result<Merged, String> {
    let root = Node::parse(existing);
    let Some(fields) = &root.fields else {
        return Err(
            "not a parameter file `(imu: (...), uwb: (...), ...)`: it does not parse as one".into(),
        );
    };
    let sensor = calibration.sensor;
    let offset = |text: &str| text.as_ptr().addr() - existing.as_ptr().addr();
    let mut merged = Merged {
        text: String::new(),
        sensor,
        new_section: false,
        replaced: Vec::new(),
        added: Vec::new(),
        kept: Vec::new(),
    };
    let text = if let Some((_, section)) = fields.iter().rev().find(|(k, _)| *k == sensor) {
        let Some(section_fields) = &section.fields else {
            return Err(format!(
                "its `{sensor}` section is not a struct of named fields `(field: value, ...)`"
            ));
        };
        let at = offset(section.text);
        let (open, close) = value_span(section.text);
        let edits = section_edits(
            existing,
            at + open,
            at + close - 1,
            section_fields
                .iter()
                .map(|(key, value)| (offset(key), *key, offset(value.text), value.text)),
            calibration,
            &mut merged,
        );
        apply(existing, edits)
    } else {
        merged.new_section = true;
        merged.added = calibration.params.iter().map(|p| p.field).collect();
        let close = existing
            .rfind(')')
            .ok_or("not a parameter file: no closing `)`")?;
        let body = existing[..close].trim_end();
        let comma = if body.ends_with(',') || body.ends_with('(') {
            ""
        } else {
            ","
        };
        format!(
            "{body}{comma}\n    {sensor}: {},\n{}",
            section_value(calibration),
            &existing[close..]
        )
    };
    let head = format!("// {command}\n");
    merged.text = if text.lines().any(|l| l == head.trim_end()) {
        text
    } else {
        head + &text
    };
    Ok(merged)
}

/// One change to a text: the bytes `start..end` replaced by `with`.
struct Edit {
    start: usize,
    end: usize,
    with: String,
}

/// `text` with `edits` (none overlapping) made.
fn apply(text: &str, mut edits: Vec<Edit>) -> String {
    // Stable: insertions at one place keep the order they were made in.
    edits.sort_by_key(|e| (e.start, e.end));
    let mut out = String::with_capacity(text.len());
    let mut at = 0;
    for e in edits {
        debug_assert!(e.start >= at, "overlapping edits");
        out.push_str(&text[at..e.start]);
        out.push_str(&e.with);
        at = e.end;
    }
    out.push_str(&text[at..]);
    out
}

/// The edits that put `cal`'s fields into the section whose `(` and `)` are at `open` and
/// `close` of `text`, its fields given as (key's offset, key, value's offset, value's text);
/// `merged` learns which fields were replaced, added and kept.
fn section_edits<'a>(
    text: &str,
    open: usize,
    close: usize,
    fields: impl Iterator<Item = (usize, &'a str, usize, &'a str)>,
    cal: &Calibration,
    merged: &mut Merged,
) -> Vec<Edit> {
    let line_start = |at: usize| text[..at].rfind('\n').map_or(0, |i| i + 1);
    let starts_line = |at: usize| text[line_start(at)..at].trim().is_empty();
    let indent_of = |at: usize| {
        let l = line_start(at);
        let n = text[l..].len() - text[l..].trim_start_matches([' ', '\t']).len();
        text[l..l + n].to_owned()
    };
    // (key, key offset, value's own text span) of each field; a key given twice: the last.
    let fields: Vec<(&str, usize, (usize, usize))> = fields
        .map(|(key_at, key, value_at, value)| {
            let (s, e) = value_span(value);
            (key, key_at, (value_at + s, value_at + e))
        })
        .collect();
    let closing_indent = indent_of(open);
    let indent = fields
        .iter()
        .rev()
        .find(|(_, k, _)| starts_line(*k))
        .map_or_else(
            || format!("{closing_indent}    "),
            |(_, k, _)| indent_of(*k),
        );
    let mut edits = Vec::new();
    // A field written on the line of something else gets its own line, its comment above.
    let own_line = |at: usize, comment: &str| Edit {
        start: text[..at].trim_end().len(),
        end: at,
        with: format!("\n{indent}{comment}\n{indent}"),
    };
    let mut broke_a_line = false;
    for p in &cal.params {
        let Some(&(_, key_at, (vs, ve))) = fields.iter().rev().find(|(k, _, _)| *k == p.field)
        else {
            merged.added.push(p.field);
            continue;
        };
        merged.replaced.push((p.field, text[vs..ve].to_owned()));
        let comment = param_comment(p);
        if starts_line(key_at) {
            // The comments a calibration wrote directly above go; the user's stay.
            let mut l = line_start(key_at);
            while l > 0 {
                let above = line_start(l - 1);
                let line = &text[above..l];
                if !line.trim_start().starts_with("//") {
                    break;
                }
                if is_param_comment(line) {
                    edits.push(Edit {
                        start: above,
                        end: l,
                        with: String::new(),
                    });
                }
                l = above;
            }
            let l = line_start(key_at);
            edits.push(Edit {
                start: l,
                end: l,
                with: format!("{}{comment}\n", indent_of(key_at)),
            });
        } else {
            edits.push(own_line(key_at, &comment));
            broke_a_line = true;
        }
        edits.push(Edit {
            start: vs,
            end: ve,
            with: param_value(p),
        });
    }
    for (key, ..) in &fields {
        if !cal.params.iter().any(|p| p.field == *key) && !merged.kept.iter().any(|k| k == key) {
            merged.kept.push((*key).to_owned());
        }
    }
    // The last field needs a comma before anything added after it.
    let added: Vec<&Param> = cal
        .params
        .iter()
        .filter(|p| merged.added.contains(&p.field))
        .collect();
    if let Some(&(.., (_, ve))) = fields.iter().max_by_key(|(_, k, _)| *k)
        && !added.is_empty()
        && !text[skip_blank(text.as_bytes(), ve)..].starts_with(',')
    {
        edits.push(Edit {
            start: ve,
            end: ve,
            with: ",".into(),
        });
    }
    let mut lines = String::new();
    for p in &added {
        let _ = writeln!(
            lines,
            "{indent}{}\n{indent}{}: {},",
            param_comment(p),
            p.field,
            param_value(p)
        );
    }
    if starts_line(close) {
        if !lines.is_empty() {
            let l = line_start(close);
            edits.push(Edit {
                start: l,
                end: l,
                with: lines,
            });
        }
    } else if !lines.is_empty() || broke_a_line {
        // `(a: 1)` on one line: what is added goes on lines of its own, `)` on the last.
        let start = text[..close].trim_end().len().max(open + 1);
        if broke_a_line && lines.is_empty() {
            let last = &text[..start];
            let comma = if last.ends_with(',') || last.ends_with('(') {
                ""
            } else {
                ","
            };
            edits.push(Edit {
                start,
                end: close,
                with: format!("{comma}\n{closing_indent}"),
            });
        } else {
            edits.push(Edit {
                start,
                end: close,
                with: format!("\n{lines}{closing_indent}"),
            });
        }
    }
    edits
}

/// The span of the value itself in `text`, a RON value as a field's raw text holds it (which
/// may carry comments before and after): from its first character to past its last.
fn value_span(text: &str) -> (usize, usize) {
    let start = skip_blank(text.as_bytes(), 0);
    let b = text.as_bytes();
    let (mut i, mut end, mut depth) = (start, start, 0i32);
    while i < b.len() {
        match b[i] {
            // A comment: past the value at the top level, skipped inside it.
            b'/' if matches!(b.get(i + 1), Some(b'/' | b'*')) => {
                if depth == 0 {
                    break;
                }
                i = skip_literal(b, i);
                continue;
            }
            b'"' => {
                i = skip_literal(b, i);
                end = i.min(b.len());
                continue;
            }
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth -= 1,
            c if c.is_ascii_whitespace() => {
                i += 1;
                continue;
            }
            _ => {}
        }
        i += 1;
        end = i.min(b.len());
    }
    (start, end)
}

/// Why a calibration could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// A capture that cannot be read, or is of the wrong kind.
    #[error(transparent)]
    Capture(#[from] feel_capture::CaptureError),
    /// A capture readable but unusable for this calibration (too short, no channel).
    #[error("{}: {why}", file.display())]
    Unusable {
        /// The capture.
        file: PathBuf,
        /// Why.
        why: String,
    },
    /// A bad survey or option.
    #[error("{0}")]
    Input(String),
    /// The plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::study::plot::PlotError),
}

/// `(median, quantile q)` helpers: the `q`-quantile of sorted `v` by linear interpolation.
pub(crate) fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    let next = sorted.get(i + 1).copied().unwrap_or(sorted[i]);
    sorted[i] + f * (next - sorted[i])
}

/// Mean and sample standard deviation of `v` (σ 0 for fewer than two).
pub(crate) fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// The file name of `path` for sources and comments.
pub(crate) fn name_of(path: &std::path::Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combine_weights_by_inverse_variance_and_widens_on_scatter() {
        // Two agreeing figures: the weighted mean, σ = 1/√(1/1 + 1/4).
        let c = Estimate::combine(&[Estimate::new(1.0, 1.0), Estimate::new(1.5, 2.0)]).unwrap();
        assert!((c.value - (1.0 + 1.5 / 4.0) / 1.25).abs() < 1e-12);
        assert!((c.sigma - 1.25f64.powf(-0.5)).abs() < 1e-12);
        // Two figures 10σ apart: χ² = 50, the Birge ratio √50 widens σ.
        let c = Estimate::combine(&[Estimate::new(0.0, 1.0), Estimate::new(10.0, 1.0)]).unwrap();
        assert!((c.value - 5.0).abs() < 1e-12);
        assert!((c.sigma - 50f64.sqrt() / 2f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn params_file_is_ron_with_the_fields_and_their_comments() {
        let cal = Calibration {
            sensor: "uwb",
            model: "Dwm1001Params",
            captures: vec!["a.lec".into()],
            figures: Vec::new(),
            params: vec![Param {
                field: "sigma_los_m",
                estimate: Estimate::new(0.0512, 0.0011),
                unit: "m",
                source: "a.lec: pooled σ".into(),
            }],
            undetermined: Vec::new(),
            notes: Vec::new(),
            allan: Vec::new(),
        };
        let text = params_ron(&[cal], "feel calibrate uwb a.lec");
        assert!(text.contains("// ±0.0011 m (1σ); a.lec: pooled σ\n        sigma_los_m: 0.0512,"));
        let v: ron::Value = ron::from_str(&text).unwrap();
        let ron::Value::Map(m) = v else {
            panic!("not a struct: {text}")
        };
        assert_eq!(m.len(), 1);
    }
}
