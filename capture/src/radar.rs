//! AWR1843 running the TI mmWave SDK 3.x out-of-box demo: the UART output stream, as TI's
//! mmWave Demo Visualizer saves it (`.dat`, the raw bytes of the data port).
//!
//! Layout (TI, "Understanding the Out of Box Demo Data Output", mmWave Industrial Toolbox /
//! Radar Toolbox; SDK 3.x `MmwDemo_output_message_header`), all little endian:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic word: u16 0x0102, 0x0304, 0x0506, 0x0708 = bytes `02 01 04 03 06 05 08 07` |
//! | 8 | 4 | version: SDK version, major·2²⁴ + minor·2¹⁶ + bugfix·2⁸ + build |
//! | 12 | 4 | total packet length in bytes, header and padding included |
//! | 16 | 4 | platform (`0xA1843` for the xWR1843) |
//! | 20 | 4 | frame number |
//! | 24 | 4 | time in CPU cycles when the message was created |
//! | 28 | 4 | number of detected objects |
//! | 32 | 4 | number of TLVs |
//! | 36 | 4 | subframe number |
//!
//! then the TLVs, each a u32 type and a u32 length followed by `length` bytes of payload: in
//! SDK 3.x the length counts the payload only, not the 8-byte TLV header (TI's table for the
//! detected points gives its length as the number of objects × the size of
//! `DPIF_PointCloudCartesian`). This reader implements that reading. Type 1 is the detected
//! points (x, y, z in m and radial velocity in m/s, f32 each: 16 bytes a point); type 7 the
//! side info (SNR and noise, i16 each in units of 0.1 dB: 4 bytes a point); every other type
//! is skipped by its length. The packet is padded to a multiple of 32 bytes
//! (`MMWDEMO_OUTPUT_MSG_SEGMENT_LEN`).
//!
//! The reader resynchronises on the magic word after garbage, lost bytes or a truncated frame,
//! and counts what it skipped: docs/replay.md.

use crate::bytes::Cursor;

/// The magic word that starts every packet, as bytes on the wire.
pub const MAGIC: [u8; 8] = [0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07];
/// Bytes of the frame header, magic word included (SDK 3.x).
pub const HEADER_LEN: usize = 40;
/// Bytes of a TLV's header (type and length, u32 each).
pub const TLV_HEADER_LEN: usize = 8;
/// Packets are padded to a multiple of this many bytes (TI: `MMWDEMO_OUTPUT_MSG_SEGMENT_LEN`).
pub const PACKET_ALIGN: usize = 32;
/// The largest total packet length accepted, bytes; a larger one is a corrupted length field.
/// An engineering bound above the demo's largest TLV, the range-Doppler heat map (range bins ×
/// Doppler bins × 2 bytes: 512 KiB at 1024 × 256).
pub const MAX_PACKET_LEN: usize = 1 << 20;
/// TLV type of the detected points (`MMWDEMO_OUTPUT_MSG_DETECTED_POINTS`).
pub const TLV_DETECTED_POINTS: u32 = 1;
/// TLV type of the points' side info (`MMWDEMO_OUTPUT_MSG_DETECTED_POINTS_SIDE_INFO`).
pub const TLV_SIDE_INFO: u32 = 7;
/// Bytes of one detected point (x, y, z, velocity: f32 each).
pub const POINT_LEN: usize = 16;
/// Bytes of one point's side info (SNR, noise: i16 each).
pub const SIDE_INFO_LEN: usize = 4;

/// The header fields a frame carries besides its points (the lengths and counts are derived
/// from the points when written).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct FrameHeader {
    /// SDK version, major·2²⁴ + minor·2¹⁶ + bugfix·2⁸ + build (e.g. `0x0305_0004` for 3.5.0.4).
    pub version: u32,
    /// Device type, `0xA1843` for the xWR1843.
    pub platform: u32,
    /// Frame number, counted by the device from its reset.
    pub frame_number: u32,
    /// Time in CPU cycles when the message was created (the R4F's cycle counter; wraps).
    pub time_cpu_cycles: u32,
    /// Subframe number, 0 without advanced subframes.
    pub subframe_number: u32,
}

/// One point's side info (TLV type 7), as the demo sends it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct SideInfo {
    /// CFAR signal-to-noise ratio, 0.1 dB.
    pub snr_01db: i16,
    /// CFAR noise level, 0.1 dB.
    pub noise_01db: i16,
}

/// One detected point (TLV type 1), in the sensor frame of the demo: x right, y forward
/// (boresight), z up.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DetectedPoint {
    /// x, m.
    pub x_m: f32,
    /// y (boresight), m.
    pub y_m: f32,
    /// z, m.
    pub z_m: f32,
    /// Radial (Doppler) velocity, m/s, positive away from the sensor.
    pub radial_mps: f32,
    /// SNR and noise, when the frame carried side info.
    pub side: Option<SideInfo>,
}

/// One frame of the stream.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct RadarFrame {
    /// The header's own fields.
    pub header: FrameHeader,
    /// The detected points in the demo's order.
    pub points: Vec<DetectedPoint>,
}

/// The header's cycle counter unwrapped across its 32-bit wraps: the first count as it is,
/// each later one plus the cycles since the one before, modulo 2³² (so frames must be less
/// than one wrap apart: 21.47 s at the AWR1843's 200 MHz).
#[derive(Debug, Clone, Copy, Default)]
pub struct CycleClock {
    total: u64,
    last: Option<u32>,
}

impl CycleClock {
    /// The unwrapped count of a frame whose header reads `cycles`, frames in stream order.
    pub fn advance(&mut self, cycles: u32) -> u64 {
        self.total += u64::from(self.last.map_or(cycles, |l| cycles.wrapping_sub(l)));
        self.last = Some(cycles);
        self.total
    }
}

/// Why a packet that began with the magic word was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DropReason {
    /// The input ends before the packet does (a truncated last frame).
    #[error("truncated: the packet needs {needed} bytes, the input has {available} left")]
    Truncated {
        /// Bytes the header says the packet has (or the header's own length).
        needed: usize,
        /// Bytes left in the input from the magic word on.
        available: usize,
    },
    /// The total packet length is not a multiple of 32 from 64 (the first above the 40-byte
    /// header) to 1 MiB.
    #[error("total packet length {total} is not a multiple of 32 from 64 to 1 MiB")]
    BadLength {
        /// The length field's value, bytes.
        total: u32,
    },
    /// Another magic word starts inside the packet: bytes of this one were lost.
    #[error("another magic word starts {at} bytes into the {total}-byte packet")]
    Interrupted {
        /// Offset of the inner magic word from this packet's start, bytes.
        at: usize,
        /// The length field's value, bytes.
        total: usize,
    },
    /// A TLV runs past the packet's end, or fewer TLVs fit than the header counts.
    #[error("TLV {index} runs past the packet's end")]
    TlvOverrun {
        /// The TLV's index in the packet, from 0.
        index: u32,
    },
    /// A points or side-info TLV whose length does not match the header's object count.
    #[error("TLV type {tlv_type} has {length} bytes, {objects} objects need {expected}")]
    TlvLength {
        /// The TLV's type.
        tlv_type: u32,
        /// Its length field, bytes.
        length: u32,
        /// The header's number of detected objects.
        objects: u32,
        /// The length the objects need, bytes.
        expected: u64,
    },
    /// A points or side-info TLV given twice.
    #[error("TLV type {tlv_type} appears twice")]
    DuplicateTlv {
        /// The TLV's type.
        tlv_type: u32,
    },
    /// More bytes after the last TLV than padding to 32 bytes leaves.
    #[error("{trailing} bytes after the last TLV, padding is at most 31")]
    Trailing {
        /// Bytes after the last TLV.
        trailing: usize,
    },
}

impl serde::Serialize for DropReason {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// A packet that was dropped, and where.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct DroppedFrame {
    /// Offset of its magic word in the input, bytes.
    pub offset: usize,
    /// Why it was dropped.
    pub reason: DropReason,
}

/// What a stream held: the frames read whole, and an account of what was not.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct RadarStream {
    /// The frames read whole, in stream order.
    pub frames: Vec<RadarFrame>,
    /// Where each of [`RadarStream::frames`] starts (its magic word), byte offset in the input.
    pub frame_offsets: Vec<usize>,
    /// Bytes of the frames read whole (with [`RadarStream::skipped_bytes`], the input's length).
    pub frame_bytes: usize,
    /// Bytes that belong to no frame read whole (garbage, lost frames, dropped packets).
    pub skipped_bytes: usize,
    /// Packets that began with a magic word but could not be read, in stream order.
    pub dropped: Vec<DroppedFrame>,
    /// TLVs of types other than 1 and 7 in the frames read, skipped by their length.
    pub skipped_tlvs: usize,
}

/// Reads a whole stream. Never fails: what cannot be read is skipped and counted.
pub fn read_stream(bytes: &[u8]) -> RadarStream {
    let mut out = RadarStream::default();
    let mut pos = 0;
    while let Some(start) = find_magic(bytes, pos) {
        out.skipped_bytes += start - pos;
        let packet = bytes.get(start..).unwrap_or_default();
        match read_packet(packet) {
            Ok(read) => {
                out.frames.push(read.frame);
                out.frame_offsets.push(start);
                out.frame_bytes += read.len;
                out.skipped_tlvs += read.skipped_tlvs;
                pos = start + read.len;
            }
            Err(reason) => {
                // Resynchronise on the next magic word after this one.
                let next = find_magic(bytes, start + 1).unwrap_or(bytes.len());
                out.skipped_bytes += next - start;
                out.dropped.push(DroppedFrame {
                    offset: start,
                    reason,
                });
                pos = next;
            }
        }
    }
    out.skipped_bytes += bytes.len() - pos;
    out
}

/// The offset of the first magic word at or after `from`.
fn find_magic(bytes: &[u8], from: usize) -> Option<usize> {
    bytes
        .get(from..)?
        .windows(MAGIC.len())
        .position(|w| w == MAGIC)
        .map(|i| from + i)
}

/// A packet read whole.
struct ReadPacket {
    frame: RadarFrame,
    /// Its total length, bytes.
    len: usize,
    skipped_tlvs: usize,
}

/// Reads the packet that starts at `packet[0]` (with the magic word).
fn read_packet(packet: &[u8]) -> Result<ReadPacket, DropReason> {
    let truncated = |needed| DropReason::Truncated {
        needed,
        available: packet.len(),
    };
    let mut c = Cursor::new(packet);
    let head = c.take(HEADER_LEN).ok_or(truncated(HEADER_LEN))?;
    let mut h = Cursor::new(head.get(MAGIC.len()..).unwrap_or_default());
    let mut field = || h.u32().unwrap_or_default();
    let version = field();
    let total_field = field();
    let platform = field();
    let frame_number = field();
    let time_cpu_cycles = field();
    let objects = field();
    let tlvs = field();
    let subframe_number = field();
    let total = total_field as usize;
    if total < HEADER_LEN || !total.is_multiple_of(PACKET_ALIGN) || total > MAX_PACKET_LEN {
        return Err(DropReason::BadLength { total: total_field });
    }
    // A magic word that starts before the packet's end (it may run past it).
    let seen = packet
        .get(..(total + MAGIC.len() - 1).min(packet.len()))
        .unwrap_or_default();
    if let Some(at) = find_magic(seen, 1) {
        return Err(DropReason::Interrupted { at, total });
    }
    let body = packet.get(HEADER_LEN..total).ok_or(truncated(total))?;
    let mut c = Cursor::new(body);
    let mut points: Option<Vec<DetectedPoint>> = None;
    let mut side: Option<Vec<SideInfo>> = None;
    let mut skipped_tlvs = 0;
    for index in 0..tlvs {
        let overrun = DropReason::TlvOverrun { index };
        let tlv_type = c.u32().ok_or(overrun)?;
        let length = c.u32().ok_or(overrun)?;
        let payload = c.take(length as usize).ok_or(overrun)?;
        let per_object = match tlv_type {
            TLV_DETECTED_POINTS => POINT_LEN,
            TLV_SIDE_INFO => SIDE_INFO_LEN,
            _ => {
                skipped_tlvs += 1;
                continue;
            }
        };
        let expected = u64::from(objects) * per_object as u64;
        if u64::from(length) != expected {
            return Err(DropReason::TlvLength {
                tlv_type,
                length,
                objects,
                expected,
            });
        }
        let duplicate = if tlv_type == TLV_DETECTED_POINTS {
            points.replace(read_points(payload)).is_some()
        } else {
            side.replace(read_side_info(payload)).is_some()
        };
        if duplicate {
            return Err(DropReason::DuplicateTlv { tlv_type });
        }
    }
    if c.remaining() >= PACKET_ALIGN {
        return Err(DropReason::Trailing {
            trailing: c.remaining(),
        });
    }
    let mut points = points.unwrap_or_default();
    if let Some(side) = side {
        for (p, s) in points.iter_mut().zip(side) {
            p.side = Some(s);
        }
    }
    Ok(ReadPacket {
        frame: RadarFrame {
            header: FrameHeader {
                version,
                platform,
                frame_number,
                time_cpu_cycles,
                subframe_number,
            },
            points,
        },
        len: total,
        skipped_tlvs,
    })
}

/// The points of a type-1 payload (its length a multiple of [`POINT_LEN`]).
fn read_points(payload: &[u8]) -> Vec<DetectedPoint> {
    payload
        .chunks_exact(POINT_LEN)
        .map(|chunk| {
            let mut c = Cursor::new(chunk);
            let mut f = || c.f32().unwrap_or_default();
            DetectedPoint {
                x_m: f(),
                y_m: f(),
                z_m: f(),
                radial_mps: f(),
                side: None,
            }
        })
        .collect()
}

/// The side info of a type-7 payload (its length a multiple of [`SIDE_INFO_LEN`]).
fn read_side_info(payload: &[u8]) -> Vec<SideInfo> {
    payload
        .chunks_exact(SIDE_INFO_LEN)
        .map(|chunk| {
            let mut c = Cursor::new(chunk);
            let mut f = || c.i16().unwrap_or_default();
            SideInfo {
                snr_01db: f(),
                noise_01db: f(),
            }
        })
        .collect()
}

/// The bytes the demo sends for `frame`: header, a type-1 TLV when there are points, a type-7
/// TLV when every point has side info, zero padding to a multiple of 32 bytes.
pub fn write_frame(frame: &RadarFrame) -> Vec<u8> {
    let n = frame.points.len();
    let side: Option<Vec<SideInfo>> = frame.points.iter().map(|p| p.side).collect();
    let side = side.filter(|_| n > 0);
    let mut body = Vec::new();
    let mut tlvs = 0u32;
    if n > 0 {
        tlvs += 1;
        push_tlv_header(&mut body, TLV_DETECTED_POINTS, n * POINT_LEN);
        for p in &frame.points {
            for v in [p.x_m, p.y_m, p.z_m, p.radial_mps] {
                body.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    if let Some(side) = &side {
        tlvs += 1;
        push_tlv_header(&mut body, TLV_SIDE_INFO, n * SIDE_INFO_LEN);
        for s in side {
            body.extend_from_slice(&s.snr_01db.to_le_bytes());
            body.extend_from_slice(&s.noise_01db.to_le_bytes());
        }
    }
    let total = (HEADER_LEN + body.len()).next_multiple_of(PACKET_ALIGN);
    let h = &frame.header;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&MAGIC);
    for v in [
        h.version,
        total as u32,
        h.platform,
        h.frame_number,
        h.time_cpu_cycles,
        n as u32,
        tlvs,
        h.subframe_number,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&body);
    out.resize(total, 0);
    out
}

fn push_tlv_header(out: &mut Vec<u8>, tlv_type: u32, length: usize) {
    out.extend_from_slice(&tlv_type.to_le_bytes());
    out.extend_from_slice(&(length as u32).to_le_bytes());
}
