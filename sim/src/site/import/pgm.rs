//! PGM images (netpbm): `P5` (binary; one byte a sample, or two, big-endian, when the
//! maximum value exceeds 255) and `P2` (ASCII). Header fields are separated by white space;
//! `#` starts a comment to the end of the line anywhere in the header (and, for P2, between
//! samples). One image a file; bytes after it are ignored.

use std::path::Path;

use super::image::{MAX_PIXELS, Raster};
use crate::error::LoadError;

/// A cursor over the file that knows its line.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Cursor<'_> {
    /// Line of the current position, 1-based.
    fn line(&self) -> usize {
        let before = &self.bytes[..self.pos.min(self.bytes.len())];
        1 + before.split(|&b| b == b'\n').count() - 1
    }

    /// Skips white space and comments.
    fn skip_space(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'#' {
                while self.bytes.get(self.pos).is_some_and(|&b| b != b'\n') {
                    self.pos += 1;
                }
            } else if b.is_ascii_whitespace() {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    /// The next decimal number after white space and comments; `what` names it in errors.
    fn number(&mut self, path: &Path, what: &str) -> Result<u64, LoadError> {
        self.skip_space();
        let start = self.pos;
        while self.bytes.get(self.pos).is_some_and(u8::is_ascii_digit) {
            self.pos += 1;
        }
        let text = String::from_utf8_lossy(&self.bytes[start..self.pos]);
        let after = self.bytes.get(self.pos);
        let ends_well = after.is_none_or(|b| b.is_ascii_whitespace() || *b == b'#');
        match text.parse::<u64>() {
            Ok(v) if ends_well => Ok(v),
            _ => {
                let shown: String =
                    String::from_utf8_lossy(&self.bytes[start..(start + 12).min(self.bytes.len())])
                        .split_whitespace()
                        .next()
                        .unwrap_or("end of file")
                        .to_owned();
                Err(LoadError::Line {
                    path: path.to_path_buf(),
                    line: self.line(),
                    message: format!(
                        "PGM {what}: value \"{shown}\"; allowed: a decimal whole number"
                    ),
                })
            }
        }
    }
}

/// Decodes a P2 or P5 PGM into grey levels 0–255 (scaled from its maximum value).
pub fn decode_pgm(path: &Path, bytes: &[u8]) -> Result<Raster, LoadError> {
    let binary = bytes.starts_with(b"P5");
    // The magic number is two bytes and white space or a comment follows it ("P55 5" is not
    // a P5 of width 5).
    if bytes
        .get(2)
        .is_some_and(|&b| !b.is_ascii_whitespace() && b != b'#')
    {
        let shown: String = String::from_utf8_lossy(&bytes[..bytes.len().min(12)])
            .split_whitespace()
            .next()
            .unwrap_or_default()
            .to_owned();
        return Err(LoadError::Line {
            path: path.to_path_buf(),
            line: 1,
            message: format!(
                "PGM magic number: value \"{shown}\"; allowed: P2 or P5, then white space"
            ),
        });
    }
    let mut c = Cursor { bytes, pos: 2 };
    let width = c.number(path, "width")?;
    let width_line = c.line();
    let height = c.number(path, "height")?;
    // The size's line: the zero side's, else the height's (where the size is complete).
    let size_line = if width == 0 { width_line } else { c.line() };
    let maxval = c.number(path, "maximum value")?;
    let line = c.line();
    let at_line = |message: String| LoadError::Line {
        path: path.to_path_buf(),
        line,
        message,
    };
    if !(1..=65_535).contains(&maxval) {
        return Err(at_line(format!(
            "PGM maximum value: value {maxval}; allowed: 1 to 65535"
        )));
    }
    let pixels = usize::try_from(width.saturating_mul(height)).unwrap_or(usize::MAX);
    if pixels == 0 || pixels > MAX_PIXELS {
        return Err(LoadError::Line {
            path: path.to_path_buf(),
            line: size_line,
            message: format!(
                "PGM size: value {width} × {height}; allowed: 1 to {MAX_PIXELS} pixels"
            ),
        });
    }
    let (width, height) = (width as usize, height as usize);
    let mut samples = Vec::with_capacity(pixels.min(bytes.len()));
    if binary {
        // Exactly one white-space byte separates the maximum value from the raster.
        let start = c.pos + 1;
        let wide = maxval > 255;
        let need = pixels * if wide { 2 } else { 1 };
        let raster = bytes.get(start..).unwrap_or_default();
        if raster.len() < need {
            return Err(at_line(format!(
                "PGM raster: {} bytes after the header; allowed: {need} ({width} × {height} samples of {} byte(s))",
                raster.len(),
                if wide { 2 } else { 1 }
            )));
        }
        if wide {
            samples.extend(
                raster[..need]
                    .chunks_exact(2)
                    .map(|p| u64::from(u16::from_be_bytes([p[0], p[1]]))),
            );
        } else {
            samples.extend(raster[..need].iter().map(|&b| u64::from(b)));
        }
    } else {
        for _ in 0..pixels {
            let v = c.number(path, "sample")?;
            if v > maxval {
                return Err(LoadError::Line {
                    path: path.to_path_buf(),
                    line: c.line(),
                    message: format!(
                        "PGM sample {}: value {v}; allowed: at most the maximum value {maxval}",
                        samples.len()
                    ),
                });
            }
            samples.push(v);
        }
    }
    if let Some(i) = samples.iter().position(|&v| v > maxval) {
        return Err(at_line(format!(
            "PGM sample {i} (row {}, column {}): value {}; allowed: at most the maximum value {maxval}",
            i / width,
            i % width,
            samples[i]
        )));
    }
    let scale = 255.0 / maxval as f64;
    Ok(Raster {
        width,
        height,
        gray: samples.iter().map(|&v| v as f64 * scale).collect(),
        opaque: vec![true; pixels],
    })
}
