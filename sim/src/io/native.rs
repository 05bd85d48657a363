//! `--native DIR`: a run's sensor streams as the parts would have sent them, written with
//! feel-capture's writers (formats: docs/replay.md; what is ours and what the part's:
//! docs/formats.md, "`--native DIR`").
//!
//! - `radar.dat`: one TI mmWave SDK UART packet per radar frame: points (type 1, x, y, z, v
//!   f32 in the demo's sensor frame: x right, y boresight, z up), side info (type 7, SNR and
//!   noise in 0.1 dB), frame numbers from 1, the R4F's cycle counter as the header's time.
//! - `uwb.lec` and `uwb.tlv`: per ranging cycle a PANS `lec` line and a `dwm_loc_get`
//!   response, each with the host's receive time (the cycle's arrival at the fusion core).
//! - `imu_raw.csv`: the MPU6050's 14 registers at the configured full scales.

use std::path::Path;

use feel_capture::imu::{self as raw_imu, RawSample};
use feel_capture::radar::{self as dat, DetectedPoint, FrameHeader, SideInfo};
use feel_capture::uwb::{
    self as pans, AnchorDistance, LecAnchor, LecLine, LocRecord, LocResponse, PositionMm,
};
use feel_fusion::{ImuSample, TimeUs};
use feel_sensors::GroundTruth;
use feel_sensors::imu::{AccelRange, GyroRange, STANDARD_GRAVITY_MPS2};
use feel_sensors::radar::{RadarFrame, RadarPoint};
use feel_sensors::uwb::UwbMeasurement;
use nalgebra::Point2;

use super::output::{AtomicFile, CaptureWriter, StreamFiles};
use crate::run::ObserveError;
use crate::run::replay::NLOS_FLAGGED_QUALITY;
use crate::scenario::Scenario;

/// `--native DIR`: the run's streams in the parts' own formats, `truth.csv` and `capture.ron`.
pub type NativeWriter = CaptureWriter<NativeStreams>;

/// Cycles of the AWR1843's R4F per µs: its clock is 200 MHz (AWR1843 datasheet, SWRS211,
/// §1 "Arm Cortex-R4F microcontroller clocked at 200 MHz"). The SDK's header time counts them
/// (32 bits, wrapping every 21.47 s).
pub const R4F_CYCLES_PER_US: u64 = 200;
/// SDK version written in the header: 3.5.0.4, the SDK 3.x release the demo layout is taken
/// from (docs/replay.md).
pub const SDK_VERSION: u32 = 0x0305_0004;
/// The header's platform field for an xWR1843.
pub const PLATFORM_XWR1843: u32 = 0xA1843;
/// Short address of anchor 0; anchor `i` has `ANCHOR_ADDRESS_BASE + i`. Ours: any distinct
/// 16-bit addresses would do (the replay tells anchors by their reported positions).
pub const ANCHOR_ADDRESS_BASE: u16 = 0xA000;
/// Quality factor of a position, %: 100 (the model has no quality figure; ours).
pub const POSITION_QUALITY: u8 = 100;
/// The die temperature written, °C: 25 °C, the MPU6050's specification temperature (Product
/// Specification rev. 3.4, §6: "TA = 25 °C"), `TEMP_OUT` −3920 LSB. The model has no die
/// temperature.
pub const TEMP_WRITTEN_C: f64 = 25.0;

/// The registers an MPU6050 at `accel_range` and `gyro_range` reads for the model's sample
/// `s`: z +1 g, the specific force on a level vehicle, and x, y rates 0 (the model is planar),
/// at [`TEMP_WRITTEN_C`].
pub fn raw_sample(
    s: &ImuSample<f64>,
    accel_range: raw_imu::AccelRange,
    gyro_range: raw_imu::GyroRange,
) -> RawSample {
    RawSample::from_physical(
        s.t_us,
        accel_range,
        gyro_range,
        [
            s.accel_body_mps2.x,
            s.accel_body_mps2.y,
            STANDARD_GRAVITY_MPS2,
        ],
        [0.0, 0.0, s.gyro_z_radps],
        TEMP_WRITTEN_C,
    )
}

/// The streams of `--native`: `radar.dat`, `uwb.lec`, `uwb.tlv`, `imu_raw.csv`.
pub struct NativeStreams {
    radar: AtomicFile,
    lec: AtomicFile,
    tlv: AtomicFile,
    imu: AtomicFile,
    /// The anchors as surveyed (what the tag reports with each range), mm.
    anchors: Vec<PositionMm>,
    accel_range: raw_imu::AccelRange,
    gyro_range: raw_imu::GyroRange,
    /// Frames written so far (the next frame's number less one).
    frames: u32,
}

/// The nearest whole millimetre of `m` metres (saturating).
fn mm(m: f64) -> i32 {
    (m * 1000.0).round() as i32
}

/// `v` in units of `per_unit`⁻¹, rounded and saturated to 16 bits as the part's registers are.
fn register(v: f64, per_unit: f64) -> i16 {
    (v * per_unit)
        .round()
        .clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

/// A place at height 0 (the simulator is planar: its ranges are horizontal distances), mm.
fn position_mm(p: Point2<f64>, quality: u8) -> PositionMm {
    PositionMm {
        x_mm: mm(p.x),
        y_mm: mm(p.y),
        z_mm: 0,
        quality,
    }
}

/// A radar point as the demo reports it: x right, y along boresight, z up (0: the model is
/// planar), Doppler, SNR in 0.1 dB (noise 0: the model has no CFAR noise level).
fn detected_point(p: &RadarPoint) -> DetectedPoint {
    // Azimuth counter-clockwise from boresight, so a point to the left has x < 0.
    let (s, c) = p.azimuth_rad.sin_cos();
    DetectedPoint {
        x_m: (-p.range_m * s) as f32,
        y_m: (p.range_m * c) as f32,
        z_m: 0.0,
        radial_mps: p.radial_mps as f32,
        side: Some(SideInfo {
            snr_01db: register(p.snr_db(), 10.0),
            noise_01db: 0,
        }),
    }
}

impl StreamFiles for NativeStreams {
    fn create(dir: &Path) -> Result<Self, ObserveError> {
        let mut imu = AtomicFile::create(&dir.join("imu_raw.csv"))?;
        imu.line(format_args!("{}\n", raw_imu::RAW_HEADER))?;
        Ok(Self {
            radar: AtomicFile::create(&dir.join("radar.dat"))?,
            lec: AtomicFile::create(&dir.join("uwb.lec"))?,
            tlv: AtomicFile::create(&dir.join("uwb.tlv"))?,
            imu,
            anchors: Vec::new(),
            accel_range: raw_imu::AccelRange::G2,
            gyro_range: raw_imu::GyroRange::Dps250,
            frames: 0,
        })
    }

    fn start(&mut self, scenario: &Scenario) -> Vec<(&'static str, String)> {
        let p = &scenario.parameters.sensors;
        self.anchors = scenario
            .site
            .map
            .anchors
            .iter()
            .map(|&a| position_mm(a, POSITION_QUALITY))
            .collect();
        self.accel_range = match p.imu.accel_range {
            AccelRange::G2 => raw_imu::AccelRange::G2,
            AccelRange::G4 => raw_imu::AccelRange::G4,
            AccelRange::G8 => raw_imu::AccelRange::G8,
            AccelRange::G16 => raw_imu::AccelRange::G16,
        };
        self.gyro_range = match p.imu.gyro_range {
            GyroRange::Dps250 => raw_imu::GyroRange::Dps250,
            GyroRange::Dps500 => raw_imu::GyroRange::Dps500,
            GyroRange::Dps1000 => raw_imu::GyroRange::Dps1000,
            GyroRange::Dps2000 => raw_imu::GyroRange::Dps2000,
        };
        let ms = |us: u64| us as f64 * 1e-3;
        vec![
            ("imu", r#"(file: "imu_raw.csv")"#.to_owned()),
            (
                "uwb",
                format!(
                    r#"(file: "uwb.tlv", sigma_m: {:?}, latency_ms: {:?})"#,
                    p.uwb.sigma_los_m,
                    ms(p.uwb.latency_us)
                ),
            ),
            (
                "radar",
                format!(
                    r#"(file: "radar.dat", cpu_clock_hz: {:?}, latency_ms: {:?})"#,
                    R4F_CYCLES_PER_US as f64 * 1e6,
                    ms(p.radar.latency_us)
                ),
            ),
        ]
    }

    fn imu(&mut self, s: &ImuSample<f64>) -> Result<(), ObserveError> {
        let sample = raw_sample(s, self.accel_range, self.gyro_range);
        self.imu.bytes(raw_imu::write_raw_line(&sample).as_bytes())
    }

    fn uwb(&mut self, t_us: TimeUs, m: &UwbMeasurement) -> Result<(), ObserveError> {
        let anchor = |i: usize| -> Result<PositionMm, ObserveError> {
            self.anchors.get(i).copied().ok_or_else(|| ObserveError {
                what: "uwb.tlv".into(),
                message: format!("range to anchor {i}, the map has {}", self.anchors.len()),
            })
        };
        let mut distances = Vec::with_capacity(m.ranges.len());
        for r in &m.ranges {
            distances.push(AnchorDistance {
                address: ANCHOR_ADDRESS_BASE + r.anchor as u16,
                distance_mm: mm(r.range_m).max(0) as u32,
                // The tag's NLOS flag (PANS documents no quality figure; ours).
                quality: if r.nlos_suspected {
                    NLOS_FLAGGED_QUALITY
                } else {
                    100
                },
                anchor: anchor(r.anchor)?,
            });
        }
        let position = m
            .fix
            .as_ref()
            .map(|f| position_mm(Point2::from(f.position_m), POSITION_QUALITY));
        let lec = LecLine {
            t_us,
            anchors: distances
                .iter()
                .map(|d| LecAnchor {
                    id: d.address,
                    position_mm: [d.anchor.x_mm, d.anchor.y_mm, d.anchor.z_mm],
                    distance_mm: d.distance_mm as i32,
                })
                .collect(),
            position,
        };
        self.lec.bytes(pans::write_lec_line(&lec).as_bytes())?;
        let record = LocRecord {
            t_us,
            response: LocResponse {
                status: 0,
                position,
                distances,
            },
        };
        let bytes = pans::write_tlv_record(&record).map_err(|e| ObserveError {
            what: "uwb.tlv".into(),
            message: e.to_string(),
        })?;
        self.tlv.bytes(&bytes)
    }

    fn radar(
        &mut self,
        _t_us: TimeUs,
        truth: &GroundTruth,
        _radar_pose: (Point2<f64>, f64),
        frame: &RadarFrame,
    ) -> Result<(), ObserveError> {
        self.frames += 1;
        let points = frame.points.iter().map(detected_point).collect();
        let packet = dat::write_frame(&dat::RadarFrame {
            header: FrameHeader {
                version: SDK_VERSION,
                platform: PLATFORM_XWR1843,
                frame_number: self.frames,
                time_cpu_cycles: truth.t_us.wrapping_mul(R4F_CYCLES_PER_US) as u32,
                subframe_number: 0,
            },
            points,
        });
        self.radar.bytes(&packet)
    }

    fn files(&mut self) -> Vec<&mut AtomicFile> {
        vec![&mut self.radar, &mut self.lec, &mut self.tlv, &mut self.imu]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The demo's frame back to range and azimuth: hypot(x, y) and atan2(−x, y), within the
    /// f32 rounding of x and y (2⁻²⁴ relative); the SNR to 0.05 dB.
    #[test]
    fn a_point_left_of_boresight_has_negative_x_and_its_range_and_azimuth() {
        let p = RadarPoint {
            range_m: 5.0,
            azimuth_rad: 30f64.to_radians(),
            radial_mps: -0.5,
            snr: 10f64.powf(1.234),
            ghost: false,
        };
        let d = detected_point(&p);
        assert!(d.x_m < 0.0 && d.y_m > 0.0);
        let (x, y) = (f64::from(d.x_m), f64::from(d.y_m));
        let eps = 5.0 * 2f64.powi(-24);
        assert!((x.hypot(y) - 5.0).abs() <= 2.0 * eps);
        assert!(((-x).atan2(y) - 30f64.to_radians()).abs() <= 2.0 * eps / 5.0);
        assert_eq!(d.side.map(|s| s.snr_01db), Some(123));
    }

    /// 16-bit registers saturate at the full scale: 3 g at ±2 g reads 32767, −3 g −32768.
    #[test]
    fn registers_saturate_at_the_full_scale() {
        let per_mps2 = raw_imu::AccelRange::G2.lsb_per_g() / STANDARD_GRAVITY_MPS2;
        assert_eq!(register(3.0 * STANDARD_GRAVITY_MPS2, per_mps2), i16::MAX);
        assert_eq!(register(-3.0 * STANDARD_GRAVITY_MPS2, per_mps2), i16::MIN);
        assert_eq!(register(STANDARD_GRAVITY_MPS2, per_mps2), 16384);
    }
}
