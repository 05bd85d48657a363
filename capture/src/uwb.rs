//! DWM1001 tag running Decawave's PANS firmware: the shell's `lec` lines and the binary TLV
//! response of `dwm_loc_get`, each with the host's receive time.
//!
//! Layouts from the DWM1001 Firmware API Guide (Decawave, PANS R2; the TLV types and the
//! position record as in LEAPS' "Generic API Information"): integers little endian, positions
//! and distances in millimetres, quality factors 0–100 %.
//!
//! - `lec` (shell, CSV, metres with 2 decimals as PANS prints them):
//!   `DIST,<n>,AN0,<id>,<x>,<y>,<z>,<d>,…,AN<n−1>,…,POS,<x>,<y>,<z>,<qf>` (`POS,…` missing
//!   while the tag has no position). Our log prefixes each line with the host time:
//!   `<t_s>,DIST,…`, seconds with up to 6 decimals.
//! - `dwm_loc_get` response, TLVs of a type byte, a length byte and the value: `0x40` status
//!   (1 byte, 0 = ok); `0x41` position (13 bytes: x, y, z i32 mm, quality u8); `0x49` ranging
//!   (1 byte count, then per anchor 20 bytes: short address u16, distance u32 mm, distance
//!   quality u8, the anchor's position x, y, z i32 mm and quality u8 — the tag's layout; an
//!   anchor node answers with 8-byte addresses and no positions, not read here). Our log
//!   frames each response as a record: host time u64 µs, response length u16, the response.

use std::fmt::Write as _;

use crate::bytes::Cursor;
use crate::error::ParseError;
use crate::text::{format_fixed, lines, parse_fixed};

/// TLV type of the status code.
pub const TLV_STATUS: u8 = 0x40;
/// TLV type of the tag's position.
pub const TLV_POSITION: u8 = 0x41;
/// TLV type of the ranging results (distances with the anchors' positions).
pub const TLV_DISTANCES: u8 = 0x49;
/// Bytes of a position record (x, y, z i32, quality u8).
pub const POSITION_LEN: usize = 13;
/// Bytes of one anchor's entry in a tag's `0x49` value.
pub const DISTANCE_LEN: usize = 2 + 4 + 1 + POSITION_LEN;
/// The most distances a `0x49` value can hold: its length is one byte, (255 − 1) / 20.
pub const MAX_DISTANCES: usize = (255 - 1) / DISTANCE_LEN;
/// Bytes of a log record's framing: host time u64 µs and response length u16.
pub const RECORD_HEADER_LEN: usize = 8 + 2;

/// A position as PANS reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct PositionMm {
    /// x, mm.
    pub x_mm: i32,
    /// y, mm.
    pub y_mm: i32,
    /// z, mm.
    pub z_mm: i32,
    /// Quality factor, % (0–100).
    pub quality: u8,
}

/// One anchor's entry in a `dwm_loc_get` response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct AnchorDistance {
    /// The anchor's 16-bit short address.
    pub address: u16,
    /// Distance from the tag, mm.
    pub distance_mm: u32,
    /// Distance quality factor, % (0–100).
    pub quality: u8,
    /// The anchor's configured position.
    pub anchor: PositionMm,
}

/// A `dwm_loc_get` response.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize)]
pub struct LocResponse {
    /// Status code: 0 ok, 1 unknown command or broken TLV frame, 2 internal error, 3 invalid
    /// parameter, 4 busy, 5 operation not permitted.
    pub status: u8,
    /// The tag's position (`0x41`), when the response holds one.
    pub position: Option<PositionMm>,
    /// The ranging results (`0x49`), empty when the response holds none.
    pub distances: Vec<AnchorDistance>,
}

/// A response with the host time it arrived.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct LocRecord {
    /// Host receive time, µs.
    pub t_us: u64,
    /// The response.
    pub response: LocResponse,
}

/// A record of a TLV log that was skipped, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BadRecord {
    /// Offset of the record's framing in the log, bytes.
    pub offset: usize,
    /// What is wrong with its response, at its byte offset in the log.
    pub error: ParseError,
}

/// What a TLV log held.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct TlvLog {
    /// The records read whole, in log order.
    pub records: Vec<LocRecord>,
    /// Where each of [`TlvLog::records`] starts (its framing), byte offset in the log.
    pub record_offsets: Vec<usize>,
    /// Records whose framing was intact but whose response was broken; skipped.
    pub bad: Vec<BadRecord>,
    /// Bytes at the end that do not make a whole record (a truncated last record).
    pub truncated_bytes: usize,
    /// TLVs of types other than `0x40`, `0x41`, `0x49`, skipped by their length.
    pub skipped_tlvs: usize,
}

/// Reads a TLV log. Never fails: a broken response is skipped and listed, a truncated tail
/// counted.
pub fn read_tlv_log(bytes: &[u8]) -> TlvLog {
    let mut log = TlvLog::default();
    let mut c = Cursor::new(bytes);
    while c.remaining() > 0 {
        let offset = c.pos();
        let record = c
            .u64()
            .zip(c.u16())
            .and_then(|(t_us, len)| c.take(len as usize).map(|body| (t_us, body)));
        let Some((t_us, body)) = record else {
            log.truncated_bytes = bytes.len() - offset;
            break;
        };
        match read_loc_response(body) {
            Ok((response, skipped)) => {
                log.skipped_tlvs += skipped;
                log.records.push(LocRecord { t_us, response });
                log.record_offsets.push(offset);
            }
            Err(err) => log.bad.push(BadRecord {
                offset,
                error: err.shifted(offset + RECORD_HEADER_LEN),
            }),
        }
    }
    log
}

/// Reads one `dwm_loc_get` response; also returns how many TLVs of other types it skipped.
/// Errors give the byte offset within `bytes`.
pub fn read_loc_response(bytes: &[u8]) -> Result<(LocResponse, usize), ParseError> {
    let mut c = Cursor::new(bytes);
    let mut status = None;
    let mut response = LocResponse::default();
    let mut skipped = 0;
    while c.remaining() > 0 {
        let at = c.pos();
        let (Some(tlv_type), Some(len)) = (c.u8(), c.u8()) else {
            return Err(ParseError::binary(at, "a TLV header needs 2 bytes"));
        };
        let value = c.take(len as usize).ok_or_else(|| {
            ParseError::binary(
                at,
                format!("TLV 0x{tlv_type:02X} of {len} bytes runs past the end"),
            )
        })?;
        let wrong = |expected: &str| {
            ParseError::binary(
                at,
                format!("TLV 0x{tlv_type:02X} has {len} bytes, expected {expected}"),
            )
        };
        match tlv_type {
            TLV_STATUS => match value {
                [code] => status = Some(*code),
                _ => return Err(wrong("1")),
            },
            TLV_POSITION => {
                if value.len() != POSITION_LEN {
                    return Err(wrong("13"));
                }
                response.position = read_position(&mut Cursor::new(value));
            }
            TLV_DISTANCES => {
                response.distances = read_distances(value)
                    .ok_or_else(|| wrong("1 + 20 per anchor, the count in its first byte"))?;
            }
            _ => skipped += 1,
        }
    }
    response.status =
        status.ok_or_else(|| ParseError::binary(0, "no status TLV (0x40) in the response"))?;
    Ok((response, skipped))
}

fn read_position(c: &mut Cursor<'_>) -> Option<PositionMm> {
    Some(PositionMm {
        x_mm: c.i32()?,
        y_mm: c.i32()?,
        z_mm: c.i32()?,
        quality: c.u8()?,
    })
}

/// A tag's `0x49` value, `None` if its length does not match its count.
fn read_distances(value: &[u8]) -> Option<Vec<AnchorDistance>> {
    let (&count, entries) = value.split_first()?;
    if entries.len() != count as usize * DISTANCE_LEN {
        return None;
    }
    entries
        .chunks_exact(DISTANCE_LEN)
        .map(|e| {
            let mut c = Cursor::new(e);
            Some(AnchorDistance {
                address: c.u16()?,
                distance_mm: c.u32()?,
                quality: c.u8()?,
                anchor: read_position(&mut c)?,
            })
        })
        .collect()
}

/// A response the writers cannot encode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// More distances than a one-byte TLV length holds.
    #[error("{0} distances, a 0x49 TLV holds at most {MAX_DISTANCES}")]
    TooManyDistances(usize),
}

/// The bytes of `response` as PANS sends them: `0x40`, then `0x41` if there is a position,
/// then `0x49` if there are distances.
pub fn write_loc_response(response: &LocResponse) -> Result<Vec<u8>, EncodeError> {
    let n = response.distances.len();
    if n > MAX_DISTANCES {
        return Err(EncodeError::TooManyDistances(n));
    }
    let mut out = vec![TLV_STATUS, 1, response.status];
    if let Some(p) = &response.position {
        out.extend_from_slice(&[TLV_POSITION, POSITION_LEN as u8]);
        push_position(&mut out, p);
    }
    if n > 0 {
        out.extend_from_slice(&[TLV_DISTANCES, (1 + n * DISTANCE_LEN) as u8, n as u8]);
        for d in &response.distances {
            out.extend_from_slice(&d.address.to_le_bytes());
            out.extend_from_slice(&d.distance_mm.to_le_bytes());
            out.push(d.quality);
            push_position(&mut out, &d.anchor);
        }
    }
    Ok(out)
}

/// One log record: host time u64 µs, response length u16, the response.
pub fn write_tlv_record(record: &LocRecord) -> Result<Vec<u8>, EncodeError> {
    let body = write_loc_response(&record.response)?;
    let mut out = Vec::with_capacity(RECORD_HEADER_LEN + body.len());
    out.extend_from_slice(&record.t_us.to_le_bytes());
    out.extend_from_slice(&(body.len() as u16).to_le_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

fn push_position(out: &mut Vec<u8>, p: &PositionMm) {
    for v in [p.x_mm, p.y_mm, p.z_mm] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.push(p.quality);
}

/// One anchor of a `lec` line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct LecAnchor {
    /// The anchor's 16-bit short address (4 hex digits in the line).
    pub id: u16,
    /// The anchor's configured position x, y, z, mm.
    pub position_mm: [i32; 3],
    /// Distance from the tag, mm.
    pub distance_mm: i32,
}

/// One `lec` line with its host time.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct LecLine {
    /// Host receive time, µs (the leading `t_s` column).
    pub t_us: u64,
    /// The anchors in the line's order (`AN0`, `AN1`, …).
    pub anchors: Vec<LecAnchor>,
    /// The tag's position (`POS,…`), when the line has one.
    pub position: Option<PositionMm>,
}

/// What a `lec` log held.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct LecLog {
    /// The `DIST` lines read whole, in log order.
    pub lines: Vec<LecLine>,
    /// `DIST` lines that could not be read (cut or garbled by the serial line), with why.
    pub bad: Vec<ParseError>,
    /// Other lines (shell prompts, echoed commands), skipped.
    pub other_lines: usize,
}

/// Digits after the point of the host time, s (µs).
const T_DECIMALS: u32 = 6;
/// Digits after the point of positions and distances, m (mm); PANS prints 2.
const MM_DECIMALS: u32 = 3;

/// Reads a `lec` log. Never fails: a broken `DIST` line is listed with its line and field,
/// other lines counted.
pub fn read_lec_log(text: &str) -> LecLog {
    let mut log = LecLog::default();
    for (line, content) in lines(text) {
        let fields: Vec<&str> = content.split(',').map(str::trim).collect();
        if fields.get(1) != Some(&"DIST") {
            log.other_lines += 1;
            continue;
        }
        match read_lec_fields(line, &fields) {
            Ok(l) => log.lines.push(l),
            Err(e) => log.bad.push(e),
        }
    }
    log
}

/// The fields of one `<t_s>,DIST,…` line.
fn read_lec_fields(line: usize, fields: &[&str]) -> Result<LecLine, ParseError> {
    let field = |i: usize, name: &str| -> Result<&str, ParseError> {
        fields.get(i).copied().ok_or_else(|| {
            ParseError::line(
                line,
                format!("ends after {} fields, before {name}", fields.len()),
            )
        })
    };
    let fixed = |i: usize, name: &str, decimals: u32| -> Result<i128, ParseError> {
        let text = field(i, name)?;
        parse_fixed(text, decimals).map_err(|why| ParseError::field(line, name, text, why))
    };
    let mm = |i: usize, name: &str| -> Result<i32, ParseError> {
        let v = fixed(i, name, MM_DECIMALS)?;
        i32::try_from(v).map_err(|_| {
            ParseError::field(
                line,
                name,
                fields.get(i).copied().unwrap_or(""),
                "is out of range",
            )
        })
    };
    let t_text = field(0, "t_s")?;
    let t_us = u64::try_from(fixed(0, "t_s", T_DECIMALS)?)
        .map_err(|_| ParseError::field(line, "t_s", t_text, "is negative"))?;
    let n_text = field(2, "n")?;
    let n: usize = n_text
        .parse()
        .map_err(|_| ParseError::field(line, "n", n_text, "is not a count of anchors"))?;
    let mut anchors = Vec::new();
    let mut i = 3;
    for k in 0..n {
        let tag = format!("AN{k}");
        let got = field(i, &tag)?;
        if got != tag {
            return Err(ParseError::field(
                line,
                &tag,
                got,
                format!("expected `{tag}`"),
            ));
        }
        let id_text = field(i + 1, "id")?;
        let id = (id_text.len() == 4)
            .then(|| u16::from_str_radix(id_text, 16).ok())
            .flatten()
            .ok_or_else(|| ParseError::field(line, "id", id_text, "is not 4 hex digits"))?;
        anchors.push(LecAnchor {
            id,
            position_mm: [mm(i + 2, "x")?, mm(i + 3, "y")?, mm(i + 4, "z")?],
            distance_mm: mm(i + 5, "d")?,
        });
        i += 6;
    }
    let position = match fields.get(i) {
        None => None,
        Some(&"POS") => {
            let qf_text = field(i + 4, "qf")?;
            let quality = qf_text
                .parse::<u8>()
                .ok()
                .filter(|q| *q <= 100)
                .ok_or_else(|| ParseError::field(line, "qf", qf_text, "is not 0 to 100"))?;
            let p = PositionMm {
                x_mm: mm(i + 1, "x")?,
                y_mm: mm(i + 2, "y")?,
                z_mm: mm(i + 3, "z")?,
                quality,
            };
            i += 5;
            Some(p)
        }
        Some(other) => {
            return Err(ParseError::field(
                line,
                "POS",
                other,
                "expected `POS` or the line's end",
            ));
        }
    };
    if fields.len() > i {
        return Err(ParseError::line(
            line,
            format!("{} fields after the last expected one", fields.len() - i),
        ));
    }
    Ok(LecLine {
        t_us,
        anchors,
        position,
    })
}

/// One `lec` line as PANS prints it, metres with 2 decimals (mm rounded to the nearest cm,
/// halves away from zero), with the host time in front and a line end.
pub fn write_lec_line(l: &LecLine) -> String {
    let m = |mm: i32| {
        let mm = i128::from(mm);
        format_fixed((mm + 5 * mm.signum()) / 10, 2)
    };
    let mut out = format!(
        "{},DIST,{}",
        format_fixed(i128::from(l.t_us), T_DECIMALS),
        l.anchors.len()
    );
    for (k, a) in l.anchors.iter().enumerate() {
        let [x, y, z] = a.position_mm;
        let _ = write!(
            out,
            ",AN{k},{:04X},{},{},{},{}",
            a.id,
            m(x),
            m(y),
            m(z),
            m(a.distance_mm)
        );
    }
    if let Some(p) = &l.position {
        let _ = write!(
            out,
            ",POS,{},{},{},{}",
            m(p.x_mm),
            m(p.y_mm),
            m(p.z_mm),
            p.quality
        );
    }
    out.push('\n');
    out
}
