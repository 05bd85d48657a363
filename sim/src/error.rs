//! Errors of loading world and scenario files ([`LoadError`]) and of building the physics
//! ([`SimError`]). Both are values, never panics; their `Display` is what `feel check` prints.

use std::fmt::Write as _;
use std::path::PathBuf;

/// Why a world or scenario file, or a plan to import, could not be loaded. Every variant
/// names the file; parse errors add line:column (or the line, or the SVG element), validation
/// errors the field, the bad value and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read (missing, unreadable, not UTF-8).
    #[error("{path}: cannot read the file: {source}")]
    Read {
        /// The file as given.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The scenario's `world` names a file that cannot be read.
    #[error(
        "{scenario}: field `world`: value \"{written}\" (resolved to {resolved}) cannot be read: {source}; allowed: a world file path relative to the scenario file"
    )]
    WorldNotFound {
        /// The scenario file.
        scenario: PathBuf,
        /// The path as the scenario wrote it.
        written: String,
        /// The path after resolving it against the scenario's folder.
        resolved: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file holds nothing but white space and comments.
    #[error("{path}: the file is empty; allowed: a `World(...)` or `Scenario(...)` value")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// RON syntax error, unknown field, missing field, unknown name (material, estimator ...),
    /// or a bad value where its place is known (a parameter override).
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Line of the error, 1-based.
        line: usize,
        /// Column of the error, 1-based.
        column: usize,
        /// The parser's description (names the field or variant and what was expected).
        message: String,
    },
    /// A file that another file names (a scenario's world, a world's map) could not be
    /// loaded: both files are named.
    #[error("{path}: field `{field}`: {inner}")]
    Inside {
        /// The file that names the other.
        path: PathBuf,
        /// Its field naming the other file.
        field: String,
        /// What went wrong in the named file.
        inner: Box<LoadError>,
    },
    /// A capture file that a manifest names could not be read: the manifest, its field and
    /// the place in the capture file (byte offset, or line and field).
    #[error("{path}: field `{field}`: {source}")]
    Capture {
        /// The manifest.
        path: PathBuf,
        /// Its field naming the file.
        field: String,
        /// What went wrong in the named file.
        source: Box<feel_capture::CaptureError>,
    },
    /// A line of a plan's text file (map YAML, PGM header) that cannot be read (`feel import`).
    #[error("{path}:{line}: {message}")]
    Line {
        /// The file.
        path: PathBuf,
        /// Line, 1-based.
        line: usize,
        /// What is wrong, with the value and what is allowed.
        message: String,
    },
    /// An element of an SVG plan that cannot be read (`feel import svg`).
    #[error("{path}:{line}: element {element}: {message}")]
    Element {
        /// The file.
        path: PathBuf,
        /// Line of the element's start tag, 1-based.
        line: u32,
        /// The element as `<path id="p3">` (without id when it has none).
        element: String,
        /// What is wrong: the attribute, the value and what is allowed.
        message: String,
    },
    /// A value parsed but is out of range or inconsistent.
    #[error("{}{}: field `{field}`: value {value}: {allowed}", path.display(), line.map_or_else(String::new, |l| format!(":{l}")))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Line where the field is written, 1-based (`None`: not located, e.g. a default).
        line: Option<usize>,
        /// Field path inside the file, e.g. `obstacles[2].shape.radius`.
        field: String,
        /// The bad value as text.
        value: String,
        /// What is allowed (and why, where it helps).
        allowed: String,
    },
}

/// Why the physics of a scenario could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SimError {
    /// A world shape that rapier cannot turn into a collider (for example a degenerate polygon).
    #[error("{part}: cannot build a collider: {reason}")]
    Collider {
        /// The obstacle, as the world file names it (`obstacles[2]`, `unmapped[0]`).
        part: String,
        /// What went wrong.
        reason: String,
    },
    /// A vehicle parameter is not finite and positive, or the centre of mass is not between
    /// the axle and the caster.
    #[error(
        "invalid vehicle parameters: every value must be finite and > 0 (rolling resistance ≥ 0), and 0 ≤ chassis_offset_m < caster_offset_m"
    )]
    Params,
}

/// The text of the file `path` read as `bytes`, or an error at the first byte that is not
/// UTF-8 (`what`: the document expected, e.g. "an SVG document").
pub(crate) fn utf8_text<'a>(
    path: &std::path::Path,
    bytes: &'a [u8],
    what: &str,
) -> Result<&'a str, LoadError> {
    std::str::from_utf8(bytes).map_err(|e| {
        invalid(
            path,
            "file",
            format!("a byte that is not UTF-8 at offset {}", e.valid_up_to()),
            format!("allowed: {what} in UTF-8"),
        )
    })
}

/// Reads a data file as text; a missing or unreadable file is [`LoadError::Read`], an empty
/// one (only white space and comments) [`LoadError::Empty`], one that is not UTF-8 an error at
/// its first bad byte ([`utf8_text`]).
pub(crate) fn read_text(path: &std::path::Path) -> Result<String, LoadError> {
    let bytes = std::fs::read(path).map_err(|source| LoadError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut text = utf8_text(path, &bytes, "a RON file")?.to_owned();
    // A byte-order mark, as some editors write one, is not part of the RON.
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    if blank_comments(&text).trim().is_empty() {
        return Err(LoadError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(text)
}

/// Parses RON text into `T`, turning the parser's error into [`LoadError::Parse`].
pub(crate) fn parse_ron<'a, T: serde::Deserialize<'a>>(
    path: &std::path::Path,
    text: &'a str,
) -> Result<T, LoadError> {
    // Implicit `Some`: optional fields are written as plain values (`name: "office"`).
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(text)
        .map_err(|e| {
            let (line, column) = (e.span.start.line, e.span.start.col);
            let mut message = ron_reason(&e.code);
            if !message.contains("field")
                && let Some((field, value)) = field_before(text, line, column)
            {
                message = format!("field `{field}`: value {value}: {message}");
            }
            LoadError::Parse {
                path: path.to_path_buf(),
                line,
                column,
                message,
            }
        })
}

/// The innermost field written before line `line`, column `column` (1-based, in characters)
/// of RON `text`, and the value written for it: what a parser error there is about. `None`
/// before the first field.
fn field_before(text: &str, line: usize, column: usize) -> Option<(String, String)> {
    let blank = blank_comments(text);
    let line_start: usize = blank
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum();
    let in_line = blank.get(line_start..)?;
    let at = line_start
        + in_line
            .char_indices()
            .nth(column.saturating_sub(1))
            .map_or(in_line.len(), |(i, _)| i);
    let head = blank.get(..at)?;
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    // The last `name:` (not `::`), name an identifier.
    let colon = head.rmatch_indices(':').map(|(i, _)| i).find(|&i| {
        !head[..i].ends_with(':')
            && !blank[i + 1..].starts_with(':')
            && head[..i].trim_end().ends_with(is_ident)
    })?;
    let name_end = head[..colon].trim_end().len();
    let name_start = head[..name_end]
        .rfind(|c| !is_ident(c))
        .map_or(0, |j| j + 1);
    let field = head[name_start..name_end].to_owned();
    // The value: up to a comma, a closing bracket or the line's end at its own depth.
    let rest = blank[colon + 1..].trim_start();
    let mut depth = 0_i32;
    let mut in_string = false;
    let end = rest
        .char_indices()
        .find(|&(_, c)| {
            match c {
                '"' => in_string = !in_string,
                '(' | '[' | '{' if !in_string => depth += 1,
                ')' | ']' | '}' if !in_string => {
                    depth -= 1;
                    return depth < 0;
                }
                ',' | '\n' if !in_string => return depth <= 0,
                _ => {}
            }
            false
        })
        .map_or(rest.len(), |(i, _)| i);
    let value = rest[..end].trim();
    (!field.is_empty() && !value.is_empty()).then(|| (field, value.to_owned()))
}

/// `text` with its `//` and `/* */` comments blanked to spaces (line breaks kept), so that
/// byte offsets and lines stay those of `text` (strings are not special-cased: the formats
/// hold no `//` inside strings that matter for this use).
fn blank_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while !rest.is_empty() {
        let (comment_len, is_comment) = if rest.starts_with("//") {
            (rest.find('\n').unwrap_or(rest.len()), true)
        } else if rest.starts_with("/*") {
            (rest.find("*/").map_or(rest.len(), |i| i + 2), true)
        } else {
            (rest.chars().next().map_or(1, char::len_utf8), false)
        };
        let (piece, after) = rest.split_at(comment_len);
        if is_comment {
            // Each byte a space (a multi-byte character becomes as many), breaks kept.
            out.extend(piece.bytes().map(|b| if b == b'\n' { '\n' } else { ' ' }));
        } else {
            out.push_str(piece);
        }
        rest = after;
    }
    out
}

/// The first identifier of a RON file after comments and `#![...]` attributes: `World` or
/// `Scenario` for the formats here.
pub(crate) fn first_identifier(text: &str) -> Option<String> {
    first_identifier_at(text).map(|(ident, _)| ident)
}

/// [`first_identifier`] and its line, 1-based.
pub(crate) fn first_identifier_at(text: &str) -> Option<(String, usize)> {
    let stripped = blank_comments(text);
    let mut rest = stripped.trim_start();
    while let Some(after) = rest.strip_prefix("#!") {
        rest = after.find(']').map_or("", |i| after[i + 1..].trim_start());
    }
    let ident: String = rest
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect();
    // Comments are blanked in place, so offsets in `stripped` are those of `text`.
    let line = stripped[..stripped.len() - rest.len()]
        .matches('\n')
        .count()
        + 1;
    (!ident.is_empty()).then_some((ident, line))
}

/// The RON parser's reason, with the name an unknown field or variant most likely misspells
/// ("did you mean `speed_kmh`?", see [`nearest_name`]).
pub(crate) fn ron_reason(code: &ron::Error) -> String {
    let mut message = code.to_string();
    if let ron::Error::NoSuchStructField {
        expected, found, ..
    }
    | ron::Error::NoSuchEnumVariant {
        expected, found, ..
    } = code
        && let Some(near) = nearest_name(found, expected.iter().copied())
    {
        let _ = write!(message, "; did you mean `{near}`?");
    }
    if matches!(code, ron::Error::IntegerOutOfBounds) {
        // Every whole-number field of our files counts or names something (seeds, counts,
        // indices, laps), so none is negative; seeds go up to 2^64 − 1.
        message.push_str("; allowed: a whole number, 0 or more, in its type's range");
    }
    message
}

/// The name in `allowed` that `given` most likely misspells, for an error's "did you mean":
/// the nearest by edit distance (insertions, deletions, substitutions and swaps of two
/// neighbours, Damerau–Levenshtein's optimal string alignment), if it is at most a third of
/// the longer name's length (at least 1), and the only one that near.
pub(crate) fn nearest_name<'a>(
    given: &str,
    allowed: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    let mut tied = false;
    for name in allowed {
        let d = edit_distance(given, name);
        if d > (given.chars().count().max(name.chars().count()) / 3).max(1) {
            continue;
        }
        match best {
            Some((b, _)) if d > b => {}
            Some((b, _)) if d == b => tied = true,
            _ => (best, tied) = (Some((d, name)), false),
        }
    }
    best.filter(|_| !tied).map(|(_, name)| name)
}

/// Optimal-string-alignment distance between `a` and `b`, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    // Rows i − 2, i − 1 and i of the table of distances between prefixes.
    let mut rows = [
        Vec::new(),
        Vec::new(),
        (0..=b.len()).collect::<Vec<usize>>(),
    ];
    for i in 1..=a.len() {
        rows.rotate_left(1);
        let mut row = vec![i; b.len() + 1];
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            row[j] = (rows[1][j] + 1)
                .min(row[j - 1] + 1)
                .min(rows[1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                row[j] = row[j].min(rows[0][j - 2] + 1);
            }
        }
        rows[2] = row;
    }
    rows[2][b.len()]
}

/// `value` as an error shows it: its text, but a number whose decimal form runs past 17
/// digits (`1e300` and `-1e-30` as f64 `Display` writes them, every zero spelt out) in
/// exponent form, as the user would have written it. A whole number that fits 64 bits (a
/// seed, a count) stays as it is.
pub(crate) fn readable(value: impl std::fmt::Display) -> String {
    let text = value.to_string();
    let digits = text.bytes().filter(u8::is_ascii_digit).count();
    if digits <= 17 || text.parse::<u64>().is_ok() || text.parse::<i64>().is_ok() {
        return text;
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => format!("{v:e}"),
        _ => text,
    }
}

/// Builds [`LoadError::Invalid`].
pub(crate) fn invalid(
    path: &std::path::Path,
    field: impl Into<String>,
    value: impl std::fmt::Display,
    allowed: impl Into<String>,
) -> LoadError {
    LoadError::Invalid {
        path: path.to_path_buf(),
        line: None,
        field: field.into(),
        value: readable(value),
        allowed: allowed.into(),
    }
}

impl LoadError {
    /// The error with the line of its field in `text`, the RON text of the file at `file`,
    /// filled in, when it is an [`LoadError::Invalid`] of that file and the field is written
    /// there.
    pub(crate) fn located(self, file: &std::path::Path, text: &str) -> Self {
        match self {
            Self::Invalid {
                path,
                line: None,
                field,
                value,
                allowed,
            } if path == file => Self::Invalid {
                line: field_line(text, &field),
                path,
                field,
                value,
                allowed,
            },
            other => other,
        }
    }
}

/// A step of a field path as errors name fields: `obstacles[2].shape.radius`, `size.0`.
#[derive(Debug, PartialEq)]
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

fn steps(field: &str) -> Option<Vec<Step<'_>>> {
    let mut out = Vec::new();
    for part in field.split('.') {
        let (name, rest) = part.split_once('[').map_or((part, ""), |(n, r)| (n, r));
        if let Ok(i) = name.parse::<usize>() {
            out.push(Step::Index(i));
        } else if !name.is_empty() {
            out.push(Step::Key(name));
        }
        for index in rest.split('[').filter(|r| !r.is_empty()) {
            out.push(Step::Index(index.trim_end_matches(']').parse().ok()?));
        }
    }
    Some(out)
}

/// Skips a comment or string at `i`, returning the index after it (`i` when none is there).
pub(crate) fn skip_literal(b: &[u8], i: usize) -> usize {
    match (b.get(i), b.get(i + 1)) {
        (Some(b'/'), Some(b'/')) => b[i..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(b.len(), |p| i + p),
        (Some(b'/'), Some(b'*')) => b[i + 2..]
            .windows(2)
            .position(|w| w == b"*/")
            .map_or(b.len(), |p| i + 2 + p + 2),
        (Some(b'"'), _) => {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            j + 1
        }
        _ => i,
    }
}

/// The index in `b` past the white space and comments from `at` on (not past a string:
/// that is a value).
pub(crate) fn skip_blank(b: &[u8], mut at: usize) -> usize {
    loop {
        while b.get(at).is_some_and(u8::is_ascii_whitespace) {
            at += 1;
        }
        let past = if b.get(at) == Some(&b'/') {
            skip_literal(b, at)
        } else {
            at
        };
        if past == at {
            return at;
        }
        at = past;
    }
}

/// From `i`, past white space, comments and an explicit `Some(` (`Some([...])`,
/// `Some(Clutter(...))`): the start of the value inside the option.
fn past_some(b: &[u8], i: usize) -> usize {
    let i = skip_blank(b, i);
    if b[i.min(b.len())..].starts_with(b"Some") {
        let open = skip_blank(b, i + 4);
        if b.get(open) == Some(&b'(') {
            return skip_blank(b, open + 1);
        }
    }
    i
}

/// From `i` (the start of a value), the index just inside its first bracket.
fn enter(b: &[u8], mut i: usize) -> Option<usize> {
    while i < b.len() {
        let j = skip_literal(b, i);
        if j != i {
            i = j;
            continue;
        }
        match b[i] {
            b'(' | b'[' => return Some(i + 1),
            b')' | b']' | b',' => return None,
            _ => i += 1,
        }
    }
    None
}

/// Walks the container whose contents start at `i`, calling `at` with the index of each
/// top-level position (after a comma or at the start) until it returns a result.
fn walk(
    b: &[u8],
    mut i: usize,
    mut at: impl FnMut(usize, usize) -> Option<usize>,
) -> Option<usize> {
    let (mut depth, mut element) = (0usize, 0usize);
    let mut start = true;
    while i < b.len() {
        let j = skip_literal(b, i);
        if j != i {
            i = j;
            continue;
        }
        if b[i].is_ascii_whitespace() {
            i += 1;
            continue;
        }
        if depth == 0 && start && !matches!(b[i], b')' | b']' | b'}') {
            if let Some(found) = at(i, element) {
                return Some(found);
            }
            start = false;
        }
        match b[i] {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' if depth == 0 => return None,
            b')' | b']' | b'}' => depth -= 1,
            b',' if depth == 0 => {
                element += 1;
                start = true;
            }
            _ => {}
        }
        i += 1;
    }
    None
}

/// The 1-based line where `field` (a path as errors name fields) is written in the RON
/// `text`, `None` when it is not written there (a default) or cannot be followed.
pub(crate) fn field_line(text: &str, field: &str) -> Option<usize> {
    let b = text.as_bytes();
    // Past `#![...]` attributes to the top-level value.
    let mut i = 0;
    while let Some(p) = text[i..].find("#![") {
        i += p + text[i + p..].find(']')? + 1;
    }
    for step in steps(field)? {
        let inside = enter(b, past_some(b, i))?;
        i = match step {
            Step::Key(name) => walk(b, inside, |p, _| {
                let rest = &text[p..];
                let after = rest.strip_prefix(name)?.trim_start();
                after
                    .strip_prefix(':')
                    .map(|v| p + rest.len() - v.trim_start().len())
            })?,
            Step::Index(n) => walk(b, inside, |p, element| (element == n).then_some(p))?,
        };
    }
    Some(text[..i].matches('\n').count() + 1)
}

/// `Ok(value)` if it is finite and > 0, else [`LoadError::Invalid`] naming `field`.
pub(crate) fn positive(path: &std::path::Path, field: &str, value: f64) -> Result<f64, LoadError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(invalid(path, field, value, "allowed: a finite number > 0"))
    }
}

/// `Ok(value)` if it is finite, else [`LoadError::Invalid`] naming `field`.
pub(crate) fn finite(path: &std::path::Path, field: &str, value: f64) -> Result<f64, LoadError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(invalid(path, field, value, "allowed: a finite number"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A misspelt name's nearest allowed one, by edit distance; none when nothing is near,
    /// or two are as near.
    #[test]
    fn a_misspelt_name_suggests_the_nearest_allowed_one() {
        let fields = ["name", "world", "speed_kmh", "seed", "laps"];
        assert_eq!(nearest_name("sped_kmh", fields), Some("speed_kmh"));
        assert_eq!(nearest_name("speed_khm", fields), Some("speed_kmh")); // a swap: 1
        assert_eq!(nearest_name("wrold", fields), Some("world"));
        assert_eq!(
            nearest_name("sigma_los", ["sigma_los_m", "quantum_m"]),
            Some("sigma_los_m")
        );
        assert_eq!(nearest_name("colour", fields), None);
        assert_eq!(nearest_name("sed", fields), Some("seed"));
        assert_eq!(nearest_name("bat", ["cat", "hat"]), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("ca", "abc"), 3); // optimal string alignment, not 2
        assert_eq!(edit_distance("", "abc"), 3);
    }

    /// Numbers far from 1 in exponent form, as written; whole numbers and short values as
    /// they are.
    #[test]
    fn errors_show_huge_and_tiny_numbers_in_exponent_form() {
        assert_eq!(readable(1e300), "1e300");
        assert_eq!(readable(-1e-30), "-1e-30");
        assert_eq!(
            readable(1.234_567_890_123_456_9e23),
            "1.2345678901234569e23"
        );
        assert_eq!(readable(0.25), "0.25");
        assert_eq!(readable(-61.5), "-61.5");
        assert_eq!(readable(u64::MAX), "18446744073709551615");
        assert_eq!(readable("1e300 m"), "1e300 m");
        assert_eq!(readable(f64::INFINITY), "inf");
    }

    #[test]
    fn field_lines_follow_keys_indices_and_tuples_past_comments() {
        let text = "#![enable(implicit_some)]\n// a world\nWorld(\n    name: \"x, (y)\",\n    size: (12.0,\n        8.0),\n    obstacles: [\n        (shape: Box(size: (1.0, 1.0)), at: (1.0, 1.0)), /* (a, b) */\n        (shape: Circle(radius: 0.25),\n            at: (7.0, 5.5)),\n    ],\n    asa: Some((theta_deg: 10.0)),\n)";
        assert_eq!(field_line(text, "size"), Some(5));
        assert_eq!(field_line(text, "size.1"), Some(6));
        assert_eq!(field_line(text, "obstacles[0].shape.size.0"), Some(8));
        assert_eq!(field_line(text, "obstacles[1].shape.radius"), Some(9));
        assert_eq!(field_line(text, "obstacles[1].at"), Some(10));
        assert_eq!(field_line(text, "asa.theta_deg"), Some(12));
        assert_eq!(field_line(text, "obstacles[2]"), None);
        assert_eq!(field_line(text, "anchors"), None);
        // Inside an explicit `Some(...)`: a list's entries, a named struct's fields.
        let text = "World(\n    anchors_as_built: Some([\n        (0.3, 0.3),\n        (12.5, 7.7),\n    ]),\n    clutter: Some(Clutter(\n        count: 5000)),\n    map: Some( /* a plan */ \"plan.ron\"),\n)";
        assert_eq!(field_line(text, "anchors_as_built[1]"), Some(4));
        assert_eq!(field_line(text, "clutter.count"), Some(7));
        assert_eq!(field_line(text, "map"), Some(8));
    }

    #[test]
    fn first_identifier_skips_comments_and_attributes() {
        let text = "// a world\n/* block\n comment */ #![enable(implicit_some)]\n  World(size: (1.0, 1.0))";
        assert_eq!(first_identifier(text).as_deref(), Some("World"));
        assert_eq!(first_identifier("// only a comment\n"), None);
        assert_eq!(
            first_identifier_at("// a sweep\n/* of\n two */\n  Sweep(name: \"x\")"),
            Some(("Sweep".to_owned(), 4))
        );
    }
}
