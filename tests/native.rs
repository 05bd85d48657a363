//! `feel run --native DIR`: the parts' own formats out, read back with feel-capture's readers
//! against the same run's `--samples` CSVs; `feel replay` of them.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]

mod common;

use std::path::{Path, PathBuf};

use common::{json, ok, temp_dir};
use feel_capture::samples::{self, RadarPointRow, RangeRow};
use feel_capture::{imu, radar, uwb};

/// E1's straight at 4 km/h, seed 1, with `--native DIR/native`, `--samples DIR/samples` and
/// `--json DIR/run.json`.
fn native_run(name: &str) -> PathBuf {
    let dir = temp_dir(name);
    let arg = |sub: &str| dir.join(sub).display().to_string();
    ok(&[
        "run",
        "scenarios/e1-straight-high.ron",
        "--native",
        &arg("native"),
        "--samples",
        &arg("samples"),
        "--json",
        &arg("run.json"),
    ]);
    dir
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap()
}

#[test]
fn native_files_read_back_as_their_formats_with_the_runs_counts_and_values() {
    let dir = native_run("native-roundtrip");
    let native = dir.join("native");
    let csv = dir.join("samples");
    let counts = json(&dir.join("run.json"))["samples"].clone();
    let count = |k: &str| counts[k].as_u64().unwrap() as usize;

    for (file, format) in [
        ("radar.dat", "ti-mmwave-uart"),
        ("uwb.lec", "dwm1001-lec"),
        ("uwb.tlv", "dwm1001-tlv-log"),
        ("imu_raw.csv", "mpu6050-raw-csv"),
    ] {
        let out = ok(&["inspect", &native.join(file).display().to_string()]);
        assert_eq!(out.lines().next(), Some(format), "{file}: {out}");
    }

    // IMU: every sample, x/y acceleration and z rate equal to imu.csv's within half an LSB
    // (±2 g: 1/16384 g; ±250 °/s: 1/131 °/s) plus imu.csv's printing (1e-6, 1e-7).
    let raw = imu::read_raw_csv(&read(&native, "imu_raw.csv")).unwrap();
    let physical = imu::read_imu_csv(&read(&csv, "imu.csv")).unwrap();
    assert_eq!(raw.len(), count("imu"));
    assert_eq!(raw.len(), physical.len());
    let accel_lsb = imu::STANDARD_GRAVITY_MPS2 / 16384.0;
    let gyro_lsb = (1.0f64 / 131.0).to_radians();
    for (r, p) in raw.iter().zip(&physical) {
        let r = r.to_physical();
        assert_eq!(r.t_us, p.t_us);
        for (axis, lsb, print) in [(0, accel_lsb, 5e-7), (1, accel_lsb, 5e-7)] {
            let d = (r.accel_mps2[axis].unwrap() - p.accel_mps2[axis].unwrap()).abs();
            assert!(d <= lsb / 2.0 + print, "t {} accel {axis}: {d}", r.t_us);
        }
        let d = (r.gyro_radps[2].unwrap() - p.gyro_radps[2].unwrap()).abs();
        assert!(d <= gyro_lsb / 2.0 + 5e-8, "t {} gz: {d}", r.t_us);
        // z: +1 g to the LSB.
        assert!((r.accel_mps2[2].unwrap() - imu::STANDARD_GRAVITY_MPS2).abs() <= accel_lsb / 2.0);
    }

    // UWB: every cycle in both logs, each range equal to uwb_ranges.csv's within half the
    // format's step plus the CSV's printing (0.05 mm), at the same host time, the anchors at
    // the world's places. TLV: 1 mm. lec: the whole mm rounded again to 1 cm as PANS
    // prints it, so 0.5 mm + 5 mm.
    let ranges: Vec<RangeRow> = samples::read(&read(&csv, "uwb_ranges.csv")).unwrap();
    let tlv = uwb::read_tlv_log(&std::fs::read(native.join("uwb.tlv")).unwrap());
    let lec = uwb::read_lec_log(&read(&native, "uwb.lec"));
    assert!(tlv.bad.is_empty() && lec.bad.is_empty() && tlv.truncated_bytes == 0);
    assert_eq!(tlv.records.len(), count("uwb"));
    assert_eq!(lec.lines.len(), count("uwb"));
    let anchors_mm = [(300, 300), (11_700, 300), (11_700, 7_700), (300, 7_700)];
    let mut tlv_ranges = Vec::new();
    for (record, line) in tlv.records.iter().zip(&lec.lines) {
        assert_eq!(record.t_us, line.t_us);
        assert_eq!(record.response.distances.len(), line.anchors.len());
        for (d, a) in record.response.distances.iter().zip(&line.anchors) {
            let i = usize::from(d.address - 0xA000);
            assert_eq!((d.anchor.x_mm, d.anchor.y_mm), anchors_mm[i]);
            assert_eq!(a.id, d.address);
            tlv_ranges.push((record.t_us, i, d.distance_mm, a.distance_mm));
        }
    }
    assert_eq!(tlv_ranges.len(), ranges.len());
    for (&(t, i, tlv_mm, lec_mm), r) in tlv_ranges.iter().zip(&ranges) {
        assert_eq!((t, i), (r.t_us, r.anchor as usize));
        let mm = r.range_m * 1000.0;
        assert!(
            (f64::from(tlv_mm) - mm).abs() <= 0.5 + 0.05,
            "{t}: {tlv_mm} vs {mm}"
        );
        assert!(
            (f64::from(lec_mm) - mm).abs() <= 0.5 + 5.0 + 0.05,
            "{t}: {lec_mm} vs {mm}"
        );
    }

    // Radar: every frame, numbered from 1; every point with radar_points.csv's Doppler
    // (f32 against 4 decimals) and SNR (0.1 dB both).
    let stream = radar::read_stream(&std::fs::read(native.join("radar.dat")).unwrap());
    assert_eq!(stream.frames.len(), count("radar"));
    assert_eq!(stream.skipped_bytes, 0);
    assert!(
        stream
            .frames
            .iter()
            .enumerate()
            .all(|(i, f)| f.header.frame_number as usize == i + 1)
    );
    let points: Vec<RadarPointRow> = samples::read(&read(&csv, "radar_points.csv")).unwrap();
    let dat: Vec<&radar::DetectedPoint> = stream.frames.iter().flat_map(|f| &f.points).collect();
    assert_eq!(dat.len(), points.len());
    for (d, p) in dat.iter().zip(&points) {
        let v = f64::from(d.radial_mps);
        assert!(
            (v - p.radial_mps).abs() <= 5e-5 + 1e-6 * v.abs(),
            "{v} vs {}",
            p.radial_mps
        );
        let snr = f64::from(d.side.unwrap().snr_01db) / 10.0;
        assert!(
            (snr - p.snr_db).abs() <= 0.05 + 1e-9,
            "{snr} vs {}",
            p.snr_db
        );
        assert_eq!(d.z_m, 0.0);
    }
}
