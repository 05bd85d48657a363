//! `feel run --native DIR`: the parts' own formats out, read back with feel-capture's readers
//! against the same run's `--samples` CSVs; `feel replay` of them.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]

mod common;

use std::path::{Path, PathBuf};

use common::{json, ok, rmse, temp_dir};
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

/// GDOP at `p` for anchors `anchors`: √trace((HᵀH)⁻¹), H the unit vectors anchor → tag.
fn gdop(anchors: &[(f64, f64)], p: (f64, f64)) -> f64 {
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for a in anchors {
        let (dx, dy) = (p.0 - a.0, p.1 - a.1);
        let n = dx.hypot(dy);
        let (ux, uy) = (dx / n, dy / n);
        sxx += ux * ux;
        sxy += ux * uy;
        syy += uy * uy;
    }
    ((sxx + syy) / (sxx * syy - sxy * sxy)).sqrt()
}

/// The run's samples and energy equal the replay's.
fn same_counts_and_energy(run: &serde_json::Value, replay: &serde_json::Value) {
    assert_eq!(run["samples"], replay["samples"]);
    for key in [
        "imu_j",
        "uwb_j",
        "radar_j",
        "sensing_j",
        "fixed_rate_sensing_j",
    ] {
        let (a, b) = (
            run["energy"][key].as_f64().unwrap(),
            replay["energy"][key].as_f64().unwrap(),
        );
        assert!(
            (a - b).abs() <= 1e-9 * a.abs(),
            "{key}: run {a}, replay {b}"
        );
    }
}

#[test]
fn a_native_capture_replays_to_the_runs_rmse_within_the_formats_quantization() {
    let dir = native_run("native-replay");
    let native = dir.join("native");
    let run = json(&dir.join("run.json"));
    let out = dir.join("replay.json").display().to_string();
    let table = ok(&[
        "replay",
        &native.join("capture.ron").display().to_string(),
        "--json",
        &out,
    ]);
    assert!(
        table.contains("uwb.tlv (dwm1001-tlv-log)") && table.contains("radar.dat (ti-mmwave-uart)")
    );
    let replay = json(Path::new(&out));
    same_counts_and_energy(&run, &replay);

    // Bound: a TLV range is the model's rounded to 1 mm, an error |e| ≤ 0.5 mm per range; a
    // least-squares fix moves by at most ‖(HᵀH)⁻¹Hᵀ‖·‖e‖ ≤ GDOP·√n·0.5 mm (the Frobenius norm
    // of (HᵀH)⁻¹Hᵀ is GDOP), n = 4 anchors. The fused position follows the fixes with gains
    // in [0, 1], so it moves no more, and by Minkowski the RMSE moves no more than the
    // positions. The radar's points are f32 (µm at 12 m) and its SNR in 0.1 dB (weights within
    // ±0.6 %), far below this.
    let anchors = [(0.3, 0.3), (11.7, 0.3), (11.7, 7.7), (0.3, 7.7)];
    let truth: Vec<samples::TruthRow> = samples::read(&read(&native, "truth.csv")).unwrap();
    let worst = truth
        .iter()
        .map(|t| gdop(&anchors, (t.x_m, t.y_m)))
        .fold(0.0, f64::max);
    let bound_m = worst * 2.0 * 0.5e-3;
    for (a, b) in rmse(&run).iter().zip(rmse(&replay)) {
        assert!(
            (a - b).abs() <= bound_m,
            "RMSE run {a}, replay {b}, bound {bound_m}"
        );
    }

    // The lec log replays the same cycles (cm ranges, no quality: flagged NLOS ranges are
    // weighted as the others, docs/replay.md).
    let manifest = read(&native, "capture.ron").replace("uwb.tlv", "uwb.lec");
    std::fs::write(native.join("lec.ron"), manifest).unwrap();
    let out = dir.join("lec.json").display().to_string();
    ok(&[
        "replay",
        &native.join("lec.ron").display().to_string(),
        "--json",
        &out,
    ]);
    same_counts_and_energy(&run, &json(Path::new(&out)));
}

/// Writes the manifest `text` as `dir/name` and checks that `feel replay` of it exits 2 with
/// every one of `expect` in its error.
fn replay_fails(dir: &Path, name: &str, text: &str, expect: &[&str]) {
    std::fs::write(dir.join(name), text).unwrap();
    let out = common::feel(&["replay", &dir.join(name).display().to_string()]);
    assert_eq!(out.status.code(), Some(2), "{name}");
    let err = common::text(&out.stderr);
    for e in expect {
        assert!(err.contains(e), "{name}: `{e}` not in {err}");
    }
}

#[test]
fn bad_native_manifests_and_files_exit_2_naming_file_place_field_and_value() {
    let dir = native_run("native-bad").join("native");
    let manifest = read(&dir, "capture.ron");
    let fails = |name: &str, text: String, expect: &[&str]| replay_fails(&dir, name, &text, expect);
    fails(
        "no-clock.ron",
        manifest.replace("cpu_clock_hz: 200000000.0, ", ""),
        &["no-clock.ron:13: field `radar`", "`frame_period_ms`"],
    );
    fails(
        "both-clocks.ron",
        manifest.replace("cpu_clock_hz:", "frame_period_ms: 7.692, cpu_clock_hz:"),
        &["field `radar.cpu_clock_hz`", "given with `frame_period_ms`"],
    );
    fails(
        "sigma-on-radar.ron",
        manifest.replace("latency_ms: 2.0)", "latency_ms: 2.0, sigma_m: 0.1)"),
        &["sigma-on-radar.ron:13: field `radar.sigma_m`", "value 0.1"],
    );
    fails(
        "negative-sigma.ron",
        manifest.replace("sigma_m: 0.05", "sigma_m: -1.0"),
        &["negative-sigma.ron:12: field `uwb.sigma_m`", "value -1"],
    );
    // Anchor A001 configured 5 m from every anchor of the map, on line 3 of the log.
    let lec = read(&dir, "uwb.lec");
    let mut lines: Vec<String> = lec.lines().map(str::to_owned).collect();
    lines[2] = lines[2].replacen(",A001,11.70,0.30,", ",A001,6.70,0.30,", 1);
    std::fs::write(dir.join("moved.lec"), lines.join("\n") + "\n").unwrap();
    fails(
        "moved-anchor.ron",
        manifest.replace("uwb.tlv", "moved.lec"),
        &[
            "moved.lec: line 3, field `anchor`",
            "`A001 at (6.700, 0.300) m`",
            "no anchor of the map",
        ],
    );
}

#[test]
fn a_dat_without_side_info_replays_with_the_declared_snr_as_one_with_that_snr_in_every_point() {
    // Two ways to the same clouds: the run's .dat with every point's side info set to 20.0 dB,
    // and the same .dat without side info (TLV 7 off) under `snr_db: 20.0`. The replays must
    // agree to the last bit; without `snr_db` the bare file is refused, naming its frame.
    let dir = native_run("native-snr").join("native");
    let stream = radar::read_stream(&std::fs::read(dir.join("radar.dat")).unwrap());
    assert!(stream.dropped.is_empty() && !stream.frames.is_empty());
    let write = |name: &str, side: Option<radar::SideInfo>| {
        let bytes: Vec<u8> = stream
            .frames
            .iter()
            .flat_map(|f| {
                let mut f = f.clone();
                for p in &mut f.points {
                    p.side = side;
                }
                radar::write_frame(&f)
            })
            .collect();
        std::fs::write(dir.join(name), bytes).unwrap();
    };
    let even = radar::SideInfo {
        snr_01db: 200,
        noise_01db: 0,
    };
    write("even.dat", Some(even));
    write("bare.dat", None);
    let manifest = read(&dir, "capture.ron");
    let replay = |name: &str, text: String| {
        std::fs::write(dir.join(name), text).unwrap();
        let out = dir.join(format!("{name}.json"));
        ok(&[
            "replay",
            &dir.join(name).display().to_string(),
            "--json",
            &out.display().to_string(),
        ]);
        json(&out)
    };
    let with_side = replay("even.ron", manifest.replace("radar.dat", "even.dat"));
    let declared = replay(
        "declared.ron",
        manifest.replace("file: \"radar.dat\",", "file: \"bare.dat\", snr_db: 20.0,"),
    );
    assert_eq!(rmse(&with_side), rmse(&declared));
    assert_eq!(with_side["samples"], declared["samples"]);

    let fails = |name: &str, text: String, expect: &[&str]| replay_fails(&dir, name, &text, expect);
    fails(
        "bare.ron",
        manifest.replace("radar.dat", "bare.dat"),
        &["bare.dat", "frame number 1", "no side info", "`snr_db`"],
    );
    fails(
        "snr-on-uwb.ron",
        manifest.replace("sigma_m: 0.05", "sigma_m: 0.05, snr_db: 20.0"),
        &["field `uwb.snr_db`", "value 20"],
    );
}

/// RMS of `v`.
fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn calibrating_the_radar_from_a_native_moving_capture_gives_the_runs_own_ego_velocity_error() {
    // Two ways to the Doppler ego-velocity's error on E1's straight: `feel calibrate radar` on
    // the `.dat` against `truth.csv` (frames timed by the 130 Hz period), and the run's own
    // fixes (`radar.csv` of `--samples`) against the truth's central differences. Along the
    // track (x) the two see the same frames the same way; across it the run rotates by the
    // IMU's heading and the calibration by the truth's, which may differ by a fraction of a
    // degree (1.11 m/s × 0.1° = 2 mm/s at most in y).
    let dir = native_run("calibrate-radar");
    let cal = dir.join("cal.json");
    ok(&[
        "calibrate",
        "radar",
        "--moving",
        &dir.join("native/radar.dat").display().to_string(),
        "--truth",
        &dir.join("native/truth.csv").display().to_string(),
        "--frame-period-ms",
        &(1000.0 / 130.0).to_string(),
        "--json",
        &cal.display().to_string(),
    ]);
    let report = json(&cal);
    let figure = |name: &str| {
        let f = report["figures"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["name"] == name)
            .unwrap_or_else(|| panic!("no figure {name}: {report}"));
        (
            f["estimate"]["value"].as_f64().unwrap(),
            f["estimate"]["sigma"].as_f64().unwrap(),
        )
    };
    let truth: Vec<samples::TruthRow> = samples::read(&read(&dir, "samples/truth.csv")).unwrap();
    let fixes: Vec<samples::RadarFixRow> = samples::read(&read(&dir, "samples/radar.csv")).unwrap();
    let velocity = |t_us: u64| {
        let i = truth
            .partition_point(|r| r.t_us < t_us)
            .clamp(1, truth.len() - 2);
        let (a, b) = (&truth[i - 1], &truth[i + 1]);
        let dt = (b.t_us - a.t_us) as f64 * 1e-6;
        ((b.x_m - a.x_m) / dt, (b.y_m - a.y_m) / dt)
    };
    let (mut ex, mut ey) = (Vec::new(), Vec::new());
    for f in &fixes {
        let (vx, vy) = velocity(f.fix.t_meas_us);
        ex.push(f.fix.vx_mps - vx);
        ey.push(f.fix.vy_mps - vy);
    }
    let (run_x, run_y) = (rms(&ex), rms(&ey));
    let ((cal_x, sigma_x), (cal_y, _)) = (
        figure("ego-velocity error x (world), RMS"),
        figure("ego-velocity error y (world), RMS"),
    );
    println!(
        "ego-velocity RMS, m/s: x {cal_x:.5} ± {sigma_x:.5} calibrated, {run_x:.5} in the run; y {cal_y:.5}, {run_y:.5}"
    );
    assert_eq!(figure("ego-velocity fits").0, 1.0, "every frame fits");
    assert!(
        (cal_x - run_x).abs() < 3.0 * sigma_x,
        "x: {cal_x} vs {run_x}"
    );
    assert!((cal_y - run_y).abs() < 0.002, "y: {cal_y} vs {run_y}");
}

/// Writes `request` to the UART API pty `file` and reads one whole `dwm_loc_get` answer.
#[cfg(unix)]
fn api_request(file: &mut std::fs::File, request: &[u8]) -> Vec<u8> {
    use std::io::{Read as _, Write as _};
    file.write_all(request).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 512];
    loop {
        // A whole answer: the status TLV, then TLVs each as long as its length byte says.
        let mut at = 0;
        while at + 2 <= got.len() && at + 2 + usize::from(got[at + 1]) <= got.len() {
            at += 2 + usize::from(got[at + 1]);
        }
        if at == got.len() && at >= 3 && (request[0] != 0x0C || got.len() > 3 || at == 3) {
            // A status alone answers anything but `dwm_loc_get`; give the rest a moment.
            std::thread::sleep(std::time::Duration::from_millis(50));
            if !has_more(file) {
                return got;
            }
        }
        let n = file.read(&mut buf).unwrap();
        got.extend_from_slice(&buf[..n]);
    }
}

/// Whether `file` (a pty) has bytes to read now.
#[cfg(unix)]
fn has_more(file: &std::fs::File) -> bool {
    use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
    use std::os::fd::AsFd as _;
    let mut fds = [PollFd::new(file.as_fd(), PollFlags::POLLIN)];
    poll(&mut fds, PollTimeout::ZERO).is_ok_and(|n| n > 0)
}

#[cfg(unix)]
#[test]
fn serve_answers_dwm_loc_get_on_the_uart_api_pty_with_the_logs_response_by_then() {
    use std::os::unix::fs::OpenOptionsExt as _;
    let dir = native_run("native-serve-api").join("native");
    let log = uwb::read_tlv_log(&std::fs::read(dir.join("uwb.tlv")).unwrap());
    let (mut child, _) = serve(&dir, &["--speed", "4"]);
    let link = dir.join("uwb-api.tty");
    for _ in 0..200 {
        if link.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let mut api = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(nix::libc::O_NOCTTY)
        .open(&link)
        .unwrap();
    // An unknown request (type 0x0A, no value): status 1.
    assert_eq!(api_request(&mut api, &[0x0A, 0x00]), [0x40, 1, 1]);
    // dwm_loc_get twice: two of the log's responses, as many cycles apart (10 Hz) as capture
    // time passed between the answers (4× the wall time), which lies between the wall
    // times from the first answer's return to the second request, and from the first
    // request to the second answer's return; ± 1 cycle for where in a cycle each fell.
    let index_of = |answer: &[u8]| {
        let (response, _) = uwb::read_loc_response(answer).unwrap();
        log.records
            .iter()
            .position(|r| r.response == response)
            .expect("an answer the log holds")
    };
    std::thread::sleep(std::time::Duration::from_millis(500));
    let asked_first = std::time::Instant::now();
    let first = index_of(&api_request(&mut api, &[0x0C, 0x00]));
    let answered_first = std::time::Instant::now();
    std::thread::sleep(std::time::Duration::from_millis(250));
    let asked_second = std::time::Instant::now();
    let second = index_of(&api_request(&mut api, &[0x0C, 0x00]));
    let answered_second = std::time::Instant::now();
    let cycles =
        |from: std::time::Instant, to: std::time::Instant| (to - from).as_secs_f64() * 4.0 * 10.0;
    let fewest = cycles(answered_first, asked_second).floor() - 1.0;
    let most = cycles(asked_first, answered_second).ceil() + 1.0;
    println!("dwm_loc_get answered with records {first} and {second}: {fewest} to {most} apart");
    let apart = (second - first) as f64;
    assert!((fewest..=most).contains(&apart), "{first} → {second}");
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGINT).unwrap();
    assert!(child.wait().unwrap().success());
    assert!(std::fs::symlink_metadata(&link).is_err(), "link left");
}
