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

/// Reads `path` (a pty) until `len` bytes have come, or it ends.
#[cfg(unix)]
fn read_pty(path: &Path, len: usize) -> Vec<u8> {
    use std::io::Read as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(nix::libc::O_NOCTTY)
        .open(path)
        .unwrap();
    let mut out = Vec::with_capacity(len);
    let mut buf = [0u8; 4096];
    while out.len() < len {
        match file.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => out.extend_from_slice(&buf[..n]),
        }
    }
    out
}

/// `feel serve DIR` started, and the pty paths it printed (radar, uwb, imu).
#[cfg(unix)]
fn serve(dir: &Path, extra: &[&str]) -> (std::process::Child, Vec<PathBuf>) {
    use std::io::BufRead as _;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_feel"))
        .arg("serve")
        .arg(dir)
        .args(extra)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let ptys = (0..3)
        .map(|_| {
            let line = lines.next().unwrap().unwrap();
            PathBuf::from(line.split_whitespace().nth(1).unwrap())
        })
        .collect();
    (child, ptys)
}

#[cfg(unix)]
#[test]
fn serve_plays_each_file_byte_for_byte_on_its_pty_and_removes_the_links() {
    let dir = native_run("native-serve").join("native");
    let (mut child, ptys) = serve(&dir, &["--speed", "40"]);
    let files = ["radar.dat", "uwb.lec", "imu_raw.csv"];
    for (link, pty) in ["radar.tty", "uwb.tty", "imu.tty"].iter().zip(&ptys) {
        assert_eq!(&std::fs::read_link(dir.join(link)).unwrap(), pty);
    }
    let readers: Vec<_> = ptys
        .iter()
        .zip(files)
        .map(|(pty, file)| {
            let (pty, len) = (
                pty.clone(),
                std::fs::metadata(dir.join(file)).unwrap().len(),
            );
            std::thread::spawn(move || read_pty(&pty, len as usize))
        })
        .collect();
    let got: Vec<Vec<u8>> = readers.into_iter().map(|r| r.join().unwrap()).collect();
    for (bytes, file) in got.iter().zip(files) {
        assert!(
            *bytes == std::fs::read(dir.join(file)).unwrap(),
            "{file} differs"
        );
    }
    let frames = radar::read_stream(&got[0]).frames.len();
    let run = json(&dir.parent().unwrap().join("run.json"));
    assert_eq!(frames as u64, run["samples"]["radar"].as_u64().unwrap());
    assert!(child.wait().unwrap().success());
    for link in ["radar.tty", "uwb.tty", "imu.tty"] {
        assert!(
            std::fs::symlink_metadata(dir.join(link)).is_err(),
            "{link} left"
        );
    }
}

#[cfg(unix)]
#[test]
fn serve_ends_on_sigint_removing_the_links_and_bad_input_exits_2() {
    let dir = native_run("native-serve-sigint").join("native");
    let (mut child, ptys) = serve(&dir, &["--loop"]);
    // The first UWB line arrives 9.46 ms into the capture, in real time.
    let line = read_pty(&ptys[1], 40);
    assert!(
        line.starts_with(b"0.009460,DIST,"),
        "{}",
        String::from_utf8_lossy(&line)
    );
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGINT).unwrap();
    assert!(child.wait().unwrap().success());
    assert!(std::fs::symlink_metadata(dir.join("uwb.tty")).is_err());

    let empty = temp_dir("native-serve-empty");
    let out = common::feel(&["serve", &empty.display().to_string()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(common::text(&out.stderr).contains("none of radar.dat"));
    let out = common::feel(&["serve", &dir.display().to_string(), "--speed", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(common::text(&out.stderr).contains("--speed 0"));
}
