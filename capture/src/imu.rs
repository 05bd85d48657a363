//! MPU6050: the 14 raw bytes from `ACCEL_XOUT_H` (register 0x3B) to `GYRO_ZOUT_L` (0x48) with
//! the full-scale settings they were read at, and IMU samples in physical units with the units
//! declared in the column names (our `--samples` `imu.csv` is one).
//!
//! Sources: InvenSense MPU-6000/MPU-6050 Register Map and Descriptions rev. 4.2 (registers
//! 0x3B–0x48, big-endian int16, high byte first; temperature °C = TEMP_OUT / 340 + 36.53,
//! §4.18) and Product Specification rev. 3.4 (sensitivity scale factors, §6.1 gyro and §6.2
//! accelerometer).

use std::fmt::Write as _;

use crate::error::ParseError;
use crate::text::{Field, Row, Table, parse_fixed};

/// Standard gravity, m/s² (CGPM 1901; the MPU6050's g).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;
/// `TEMP_OUT` per °C, LSB (Register Map rev. 4.2 §4.18).
const TEMP_LSB_PER_C: f64 = 340.0;
/// Die temperature at `TEMP_OUT` = 0, °C (Register Map rev. 4.2 §4.18).
const TEMP_AT_ZERO_C: f64 = 36.53;
/// Bytes of one burst read from `ACCEL_XOUT_H` on: accel x, y, z, temperature, gyro x, y, z.
pub const REGISTERS_LEN: usize = 14;

/// Accelerometer full scale (`AFS_SEL`, register 0x1C). The same ranges as
/// `feel_sensors::imu::AccelRange`, which this crate may not depend on (it knows std, thiserror
/// and serde only).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum AccelRange {
    /// ±2 g, 16384 LSB/g.
    G2,
    /// ±4 g, 8192 LSB/g.
    G4,
    /// ±8 g, 4096 LSB/g.
    G8,
    /// ±16 g, 2048 LSB/g.
    G16,
}

impl AccelRange {
    /// Full scale, g (the raw CSV's `accel_fs_g`).
    pub fn full_scale_g(self) -> u32 {
        match self {
            Self::G2 => 2,
            Self::G4 => 4,
            Self::G8 => 8,
            Self::G16 => 16,
        }
    }

    /// Sensitivity, LSB/g (Product Specification §6.2).
    pub fn lsb_per_g(self) -> f64 {
        16_384.0 / f64::from(self.full_scale_g() / 2)
    }

    fn from_full_scale(g: u32) -> Option<Self> {
        [Self::G2, Self::G4, Self::G8, Self::G16]
            .into_iter()
            .find(|r| r.full_scale_g() == g)
    }
}

/// Gyroscope full scale (`FS_SEL`, register 0x1B); as `feel_sensors::imu::GyroRange`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum GyroRange {
    /// ±250 °/s, 131 LSB/(°/s).
    Dps250,
    /// ±500 °/s, 65.5 LSB/(°/s).
    Dps500,
    /// ±1000 °/s, 32.8 LSB/(°/s).
    Dps1000,
    /// ±2000 °/s, 16.4 LSB/(°/s).
    Dps2000,
}

impl GyroRange {
    /// Full scale, °/s (the raw CSV's `gyro_fs_dps`).
    pub fn full_scale_dps(self) -> u32 {
        match self {
            Self::Dps250 => 250,
            Self::Dps500 => 500,
            Self::Dps1000 => 1000,
            Self::Dps2000 => 2000,
        }
    }

    /// Sensitivity, LSB/(°/s) (Product Specification §6.1; the datasheet's rounded values).
    pub fn lsb_per_dps(self) -> f64 {
        match self {
            Self::Dps250 => 131.0,
            Self::Dps500 => 65.5,
            Self::Dps1000 => 32.8,
            Self::Dps2000 => 16.4,
        }
    }

    fn from_full_scale(dps: u32) -> Option<Self> {
        [Self::Dps250, Self::Dps500, Self::Dps1000, Self::Dps2000]
            .into_iter()
            .find(|r| r.full_scale_dps() == dps)
    }
}

/// One raw burst read with its host time and the full-scale settings it was read at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct RawSample {
    /// Host time of the read, µs.
    pub t_us: u64,
    /// Accelerometer full scale.
    pub accel_range: AccelRange,
    /// Gyroscope full scale.
    pub gyro_range: GyroRange,
    /// `ACCEL_XOUT`, `ACCEL_YOUT`, `ACCEL_ZOUT`, LSB.
    pub accel: [i16; 3],
    /// `TEMP_OUT`, LSB.
    pub temp: i16,
    /// `GYRO_XOUT`, `GYRO_YOUT`, `GYRO_ZOUT`, LSB.
    pub gyro: [i16; 3],
}

impl RawSample {
    /// The 14 register bytes, big endian, in the chip's order.
    pub fn registers(&self) -> [u8; REGISTERS_LEN] {
        let [ax, ay, az] = self.accel;
        let [gx, gy, gz] = self.gyro;
        let mut out = [0; REGISTERS_LEN];
        for (chunk, v) in out
            .chunks_exact_mut(2)
            .zip([ax, ay, az, self.temp, gx, gy, gz])
        {
            chunk.copy_from_slice(&v.to_be_bytes());
        }
        out
    }

    /// The registers the chip at `accel_range` and `gyro_range` reads for specific force
    /// `accel_mps2` (x, y, z, m/s²), rate `gyro_radps` (rad/s) and die temperature `temp_c`
    /// (°C), each rounded to the nearest LSB and held at full scale, as the ADC saturates:
    /// the inverse of [`RawSample::to_physical`].
    pub fn from_physical(
        t_us: u64,
        accel_range: AccelRange,
        gyro_range: GyroRange,
        accel_mps2: [f64; 3],
        gyro_radps: [f64; 3],
        temp_c: f64,
    ) -> Self {
        let per_mps2 = accel_range.lsb_per_g() / STANDARD_GRAVITY_MPS2;
        let per_radps = gyro_range.lsb_per_dps().to_degrees();
        // `as` saturates: beyond the 16 bits the word holds at i16::MIN or i16::MAX.
        let word = |v: f64, per_unit: f64| (v * per_unit).round() as i16;
        Self {
            t_us,
            accel_range,
            gyro_range,
            accel: accel_mps2.map(|v| word(v, per_mps2)),
            temp: word(temp_c - TEMP_AT_ZERO_C, TEMP_LSB_PER_C),
            gyro: gyro_radps.map(|v| word(v, per_radps)),
        }
    }

    /// The sample in physical units: m/s², rad/s, °C.
    pub fn to_physical(&self) -> ImuSample {
        let a = STANDARD_GRAVITY_MPS2 / self.accel_range.lsb_per_g();
        let g = std::f64::consts::PI / 180.0 / self.gyro_range.lsb_per_dps();
        ImuSample {
            t_us: self.t_us,
            accel_mps2: self.accel.map(|v| Some(f64::from(v) * a)),
            gyro_radps: self.gyro.map(|v| Some(f64::from(v) * g)),
            temp_c: Some(f64::from(self.temp) / TEMP_LSB_PER_C + TEMP_AT_ZERO_C),
        }
    }
}

/// The raw CSV's header: host time µs, full scales, the 14 register bytes as 28 hex digits.
pub const RAW_HEADER: &str = "t_us,accel_fs_g,gyro_fs_dps,regs";

/// Reads a raw CSV ([`RAW_HEADER`]); the first bad field is an error with its line.
pub fn read_raw_csv(text: &str) -> Result<Vec<RawSample>, ParseError> {
    let table = Table::parse(text)?;
    table.expect_header(RAW_HEADER)?;
    table.rows().map(|row| read_raw_row(&row?)).collect()
}

fn read_raw_row(row: &Row<'_>) -> Result<RawSample, ParseError> {
    let accel_fs: u32 = row.get(1)?;
    let gyro_fs: u32 = row.get(2)?;
    let regs: Registers = row.get(3)?;
    let range_error = |name: &str, value: u32, allowed: &str| {
        ParseError::field(row.line, name, &value.to_string(), allowed)
    };
    let accel_range = AccelRange::from_full_scale(accel_fs)
        .ok_or_else(|| range_error("accel_fs_g", accel_fs, "is not 2, 4, 8 or 16"))?;
    let gyro_range = GyroRange::from_full_scale(gyro_fs)
        .ok_or_else(|| range_error("gyro_fs_dps", gyro_fs, "is not 250, 500, 1000 or 2000"))?;
    let w = |i: usize| i16::from_be_bytes([regs.0[2 * i], regs.0[2 * i + 1]]);
    Ok(RawSample {
        t_us: row.get(0)?,
        accel_range,
        gyro_range,
        accel: [w(0), w(1), w(2)],
        temp: w(3),
        gyro: [w(4), w(5), w(6)],
    })
}

/// The 14 register bytes of a raw CSV row.
struct Registers([u8; REGISTERS_LEN]);

impl Field for Registers {
    fn parse(text: &str) -> Result<Self, String> {
        let bad = || "is not 28 hex digits (the 14 bytes from ACCEL_XOUT_H on)".to_owned();
        if text.len() != 2 * REGISTERS_LEN || !text.is_ascii() {
            return Err(bad());
        }
        let mut out = [0; REGISTERS_LEN];
        for (i, byte) in out.iter_mut().enumerate() {
            let pair = text.get(2 * i..2 * i + 2).ok_or_else(bad)?;
            *byte = u8::from_str_radix(pair, 16).map_err(|_| bad())?;
        }
        Ok(Self(out))
    }
}

/// The raw CSV of `samples`: [`RAW_HEADER`] and one line a sample.
pub fn write_raw_csv(samples: &[RawSample]) -> String {
    let mut out = format!("{RAW_HEADER}\n");
    for s in samples {
        out.push_str(&write_raw_line(s));
    }
    out
}

/// One line of the raw CSV (after [`RAW_HEADER`]), with its line end.
pub fn write_raw_line(s: &RawSample) -> String {
    let mut out = format!(
        "{},{},{},",
        s.t_us,
        s.accel_range.full_scale_g(),
        s.gyro_range.full_scale_dps()
    );
    for b in s.registers() {
        let _ = write!(out, "{b:02X}");
    }
    out.push('\n');
    out
}

/// An IMU sample in physical units; a channel the capture does not hold is `None`.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ImuSample {
    /// Time, µs.
    pub t_us: u64,
    /// Specific force x, y, z, m/s² (sensor or body frame, as the capture has it).
    pub accel_mps2: [Option<f64>; 3],
    /// Angular rate x, y, z, rad/s.
    pub gyro_radps: [Option<f64>; 3],
    /// Die temperature, °C.
    pub temp_c: Option<f64>,
}

/// A channel of a physical-units IMU CSV, from its column name `<channel>_<unit>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Channel {
    Accel(usize),
    Gyro(usize),
    Temp,
}

/// The column names a physical-units IMU CSV may have after its time column (`t_us`, or
/// `t_s` with up to 6 decimals): `a{x,y,z}_{mps2,g}`, `g{x,y,z}_{radps,dps}`, `temp_c`.
fn channel(name: &str) -> Option<(Channel, f64)> {
    let (quantity, unit) = name.split_once('_')?;
    let axis = |c: u8| b"xyz".iter().position(|&a| a == c);
    match (quantity.as_bytes(), unit) {
        ([b'a', c], "mps2") => Some((Channel::Accel(axis(*c)?), 1.0)),
        ([b'a', c], "g") => Some((Channel::Accel(axis(*c)?), STANDARD_GRAVITY_MPS2)),
        ([b'g', c], "radps") => Some((Channel::Gyro(axis(*c)?), 1.0)),
        ([b'g', c], "dps") => Some((Channel::Gyro(axis(*c)?), std::f64::consts::PI / 180.0)),
        (b"temp", "c") => Some((Channel::Temp, 1.0)),
        _ => None,
    }
}

/// Whether `header` (a CSV header line) is a physical-units IMU CSV's.
pub(crate) fn is_imu_header(header: &str) -> bool {
    let mut names = header.split(',').map(str::trim);
    matches!(names.next(), Some("t_us" | "t_s")) && {
        let rest: Vec<&str> = names.collect();
        !rest.is_empty() && rest.iter().all(|n| channel(n).is_some())
    }
}

/// Reads a physical-units IMU CSV; the first bad field is an error with its line.
pub fn read_imu_csv(text: &str) -> Result<Vec<ImuSample>, ParseError> {
    let table = Table::parse(text)?;
    let seconds = match table.names.first() {
        Some(&"t_us") => false,
        Some(&"t_s") => true,
        other => {
            return Err(ParseError::field(
                1,
                "#1",
                other.copied().unwrap_or(""),
                "expected the time column `t_us` or `t_s`",
            ));
        }
    };
    let mut channels = Vec::new();
    for (i, name) in table.names.iter().enumerate().skip(1) {
        let (ch, scale) = channel(name).ok_or_else(|| {
            ParseError::field(
                1,
                &format!("#{}", i + 1),
                name,
                "is not a{x,y,z}_{mps2,g}, g{x,y,z}_{radps,dps} or temp_c",
            )
        })?;
        if channels.iter().any(|(c, _)| *c == ch) {
            return Err(ParseError::field(
                1,
                &format!("#{}", i + 1),
                name,
                "repeats a channel",
            ));
        }
        channels.push((ch, scale));
    }
    table
        .rows()
        .map(|row| {
            let row = row?;
            let mut s = ImuSample {
                t_us: if seconds {
                    row.get::<SecondsUs>(0)?.0
                } else {
                    row.get(0)?
                },
                ..ImuSample::default()
            };
            for (i, (ch, scale)) in channels.iter().enumerate() {
                let v = Some(row.get::<f64>(i + 1)? * scale);
                match ch {
                    Channel::Accel(k) => s.accel_mps2[*k] = v,
                    Channel::Gyro(k) => s.gyro_radps[*k] = v,
                    Channel::Temp => s.temp_c = v,
                }
            }
            Ok(s)
        })
        .collect()
}

/// A time in seconds with up to 6 decimals, as whole µs.
pub(crate) struct SecondsUs(pub(crate) u64);

impl Field for SecondsUs {
    fn parse(text: &str) -> Result<Self, String> {
        parse_fixed(text, 6)
            .ok()
            .and_then(|us| u64::try_from(us).ok())
            .map(Self)
            .ok_or_else(|| "is not a time ≥ 0 s with at most 6 decimals".into())
    }
}
