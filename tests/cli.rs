//! End-to-end tests of the `feel` command and its public file formats.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]

mod common;

use std::path::Path;
use std::process::Command;

use common::{feel, temp_dir, text, without_wall_time};

/// Runs a scenario with every output on; returns (stdout, json, trace) texts.
fn run_with_outputs(dir: &Path, scenario: &str, seed: &str) -> (String, String, String) {
    let json = dir.join(format!("run-{seed}.json"));
    let trace = dir.join(format!("trace-{seed}.csv"));
    let out = feel(&[
        "run",
        scenario,
        "--seed",
        seed,
        "--json",
        json.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "feel run failed: {}",
        text(&out.stderr)
    );
    (
        text(&out.stdout),
        std::fs::read_to_string(json).unwrap(),
        std::fs::read_to_string(trace).unwrap(),
    )
}

/// With `feel_adaptive`, longer than the header's "estimator", every row's RMSE still ends
/// in the column where "RMSE cm" ends.
#[test]
fn the_results_table_keeps_its_columns_for_a_long_estimator_name() {
    let out = feel(&["run", "scenarios/busy-office.ron"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let header = stdout
        .lines()
        .find(|l| l.starts_with("estimator"))
        .expect("a table header");
    let rmse_end = header.find("RMSE cm").unwrap() + "RMSE cm".len();
    let rows: Vec<&str> = ["feel ", "imu_uwb ", "imu_radar ", "feel_adaptive "]
        .iter()
        .map(|name| stdout.lines().find(|l| l.starts_with(name)).unwrap())
        .collect();
    for row in rows {
        let name_end = row.find(' ').unwrap();
        let rmse = row[name_end..].split_whitespace().next().unwrap();
        let end = row.find(rmse).unwrap() + rmse.len();
        assert_eq!(end, rmse_end, "{row:?} against {header:?}");
    }
}

#[test]
fn run_prints_a_table_and_writes_the_public_formats() {
    let dir = temp_dir("formats");
    let (stdout, json, trace) = run_with_outputs(&dir, "scenarios/e1-straight-low.ron", "3");
    for needle in [
        "feel",
        "imu_uwb",
        "imu_radar",
        "RMSE cm",
        "energy",
        "latency",
    ] {
        assert!(stdout.contains(needle), "table lacks {needle:?}:\n{stdout}");
    }
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["scenario"], "e1-straight-low");
    assert_eq!(v["seed"], 3);
    assert_eq!(v["track_completed"], true);
    assert_eq!(v["collisions"], 0);
    let names: Vec<&str> = v["estimators"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["feel", "imu_uwb", "imu_radar"]);
    for key in [
        "imu_j",
        "uwb_j",
        "radar_j",
        "sensing_j",
        "system_j",
        "fixed_rate_sensing_j",
    ] {
        assert!(v["energy"][key].as_f64().unwrap() > 0.0, "energy.{key}");
    }
    // 1 kHz IMU over the simulated time (one sample per tick, tick 0 included).
    let sim_time_s = v["sim_time_s"].as_f64().unwrap();
    let imu = v["samples"]["imu"].as_u64().unwrap();
    assert_eq!(imu, (sim_time_s * 1000.0).round() as u64 + 1);

    let mut lines = trace.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,x_true_m,y_true_m,theta_true_rad,x_est_m,y_est_m,err_m,f_uwb_hz,f_radar_hz,sensing_power_w,nearest_m"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.iter().all(|r| r.len() == 11));
    // One row per 10 ms.
    let t1: f64 = rows[1][0].parse().unwrap();
    let t0: f64 = rows[0][0].parse().unwrap();
    assert!((t1 - t0 - 0.01).abs() < 1e-9);
}

#[test]
fn same_seed_gives_the_same_bytes_and_another_seed_differs() {
    let dir = temp_dir("determinism");
    let (_, json_a, trace_a) = run_with_outputs(&dir, "scenarios/e2-straight-high.ron", "7");
    let (_, json_b, trace_b) = run_with_outputs(&dir, "scenarios/e2-straight-high.ron", "7");
    assert!(trace_a == trace_b, "same seed, different traces");
    assert_eq!(without_wall_time(&json_a), without_wall_time(&json_b));
    let (_, json_c, trace_c) = run_with_outputs(&dir, "scenarios/e2-straight-high.ron", "8");
    assert_ne!(trace_a, trace_c);
    assert_ne!(without_wall_time(&json_a), without_wall_time(&json_c));
}

#[test]
fn samples_dir_holds_every_sensor_stream_with_its_header() {
    let dir = temp_dir("samples");
    let out = feel(&[
        "run",
        "scenarios/e1-straight-high.ron",
        "--samples",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let expected = [
        ("imu.csv", "t_us,ax_mps2,ay_mps2,gz_radps"),
        (
            "uwb.csv",
            "t_us,t_meas_us,x_m,y_m,vx_mps,vy_mps,var_x,var_y,var_vx,var_vy,n_ranges",
        ),
        ("uwb_ranges.csv", "t_us,anchor,range_m,nlos"),
        (
            "radar.csv",
            "t_us,t_meas_us,x_m,y_m,vx_mps,vy_mps,var_x,var_y,var_vx,var_vy,nearest_m,n_points",
        ),
        ("radar_points.csv", "t_us,x_m,y_m,radial_mps,snr_db,ghost"),
        (
            "radar_match.csv",
            "t_us,offered,needed,gate_m,iterations,paired,last_step_m,fix",
        ),
    ];
    for (file, header) in expected {
        let body = std::fs::read_to_string(dir.join(file)).unwrap();
        let mut lines = body.lines();
        assert_eq!(lines.next(), Some(header), "{file}");
        assert!(lines.next().is_some(), "{file} has no rows");
    }
    // A sample reaches the fusion core after it was measured.
    let uwb = std::fs::read_to_string(dir.join("uwb.csv")).unwrap();
    for row in uwb.lines().skip(1) {
        let cols: Vec<u64> = row.split(',').take(2).map(|c| c.parse().unwrap()).collect();
        assert!(
            cols[0] > cols[1],
            "t_us {} not after t_meas_us {}",
            cols[0],
            cols[1]
        );
    }
}

/// The rows of `radar_match.csv` and `radar.csv` of a run of `scenario` (a path from the
/// repository, or a file in `dir`), written into `dir`.
fn match_and_fixes(dir: &Path, scenario: &str) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let out = feel(&["run", scenario, "--samples", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let rows = |file: &str| -> Vec<Vec<f64>> {
        std::fs::read_to_string(dir.join(file))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|c| c.parse().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect()
    };
    (rows("radar_match.csv"), rows("radar.csv"))
}

/// `radar_match.csv` says what the map match did in every radar frame, and agrees with the
/// fixes of `radar.csv` and with the rules of `RadarProcessingParams`' defaults: a fix for
/// exactly the frames of `radar.csv` (by arrival time, `t_us`), each with at least the pairs
/// it needs, the pairs needed max(4, ⌈0.3 · offered⌉), at most 6 iterations, and the first
/// gate 0.5 m while an outage is under the 0.5 s hold. Without the hold the gate doubles for
/// each frame in a row without a fix, 0.5 · 2^k m up to the 2 m recovery gate. The busy
/// office has frames without a fix to show.
#[test]
fn radar_match_says_why_each_frame_has_a_fix_or_none() {
    let dir = temp_dir("match");
    let (frames, fixes) = match_and_fixes(&dir, "scenarios/busy-office.ron");
    let fixed: Vec<f64> = frames
        .iter()
        .filter(|r| r[7] == 1.0)
        .map(|r| r[0])
        .collect();
    let fixes: Vec<f64> = fixes.iter().map(|r| r[0]).collect();
    assert!(
        fixed == fixes,
        "{} fixed frames against {} rows of radar.csv, first apart at {:?}",
        fixed.len(),
        fixes.len(),
        fixed.iter().zip(&fixes).find(|(a, b)| a != b)
    );
    assert!(
        fixed.len() < frames.len(),
        "every one of {} frames has a fix",
        frames.len()
    );
    let mut since: Option<f64> = None;
    for r in &frames {
        let (offered, needed, gate, iterations, paired) = (r[1], r[2], r[3], r[4], r[5]);
        assert_eq!(needed, (0.3 * offered).ceil().max(4.0), "{r:?}");
        assert!((1.0..=6.0).contains(&iterations), "{r:?}");
        if r[7] == 1.0 {
            assert!(paired >= needed, "{r:?}");
        }
        if since.is_none_or(|t0| r[0] - t0 < 0.5e6) {
            assert_eq!(gate, 0.5, "{r:?}, outage since {since:?}");
        }
        since = if r[7] == 1.0 {
            None
        } else {
            since.or(Some(r[0]))
        };
    }

    let scenario = std::fs::read_to_string("scenarios/busy-office.ron")
        .unwrap()
        .replace("\"../", &format!("\"{}/", env!("CARGO_MANIFEST_DIR")))
        .replace(
            "sensors: (",
            "sensors: (radar_processing: (occlusion_hold_s: None), ",
        );
    let unheld = dir.join("unheld.ron");
    std::fs::write(&unheld, scenario).unwrap();
    let (frames, _) = match_and_fixes(&dir, unheld.to_str().unwrap());
    let mut lost = 0;
    for r in &frames {
        assert_eq!(
            r[3],
            (0.5 * 2f64.powi(lost)).min(2.0),
            "{r:?}, {lost} lost before"
        );
        lost = if r[7] == 1.0 { 0 } else { lost + 1 };
    }
    assert!(
        frames.iter().any(|r| r[3] == 2.0),
        "no outage widened the gate to 2 m"
    );
}

/// `feel check` takes sweep and characterization files too, loading them as `feel sweep` does:
/// the shipped grid's 3 θ' × 3 d' × 2 T × 3 γ_r + 2 × 2 fixed = 58 points × 8 seeds = 464 runs
/// (the maximum rates are among the fixed points), and its budget; a bad one exits 2 naming
/// the field, and `--all` (a scenario's option) is refused.
#[test]
fn check_takes_sweep_and_characterization_files() {
    let out = feel(&["check", "scenarios/sweeps/asa-thresholds.ron"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let said = text(&out.stdout);
    assert!(
        said.contains("58 grid point(s) × 1 scenario(s) × 8 seed(s): 464 runs")
            && said.contains("at most 1.00 cm above the same runs at the maximum rates"),
        "{said}"
    );
    let out = feel(&["check", "scenarios/sweeps/fig5-characterize.ron"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("radar: 1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 130 Hz"),
        "{}",
        text(&out.stdout)
    );
    let dir = temp_dir("check-sweep");
    let bad = dir.join("bad.ron");
    let shipped = std::fs::read_to_string("scenarios/sweeps/asa-thresholds.ron").unwrap();
    std::fs::write(
        &bad,
        shipped
            .replace(
                "\"../",
                &format!("\"{}/scenarios/", env!("CARGO_MANIFEST_DIR")),
            )
            .replace("above_max_rates_m: 0.01", "above_max_rates_m: -0.01"),
    )
    .unwrap();
    let out = feel(&["check", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("field `budget.above_max_rates_m`: value -0.01"),
        "{}",
        text(&out.stderr)
    );
    let out = feel(&["check", "scenarios/sweeps/asa-thresholds.ron", "--all"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--site and --all apply to worlds and scenarios"));
}

#[test]
fn bad_scenario_exits_2_naming_the_file() {
    let dir = temp_dir("bad");
    let path = dir.join("broken.ron");
    std::fs::write(&path, "Scenario(name: \"x\", wrold: \"w.ron\")").unwrap();
    let out = feel(&["run", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("broken.ron"), "{err}");
    assert!(err.contains("wrold"), "{err}");
}

/// Outputs that cannot be written are found before the run, with exit 2, and nothing is
/// left behind: before, a `--json` into a missing folder was found after the whole run (exit
/// 1, the summary lost), and `--json X --trace X` silently kept only the JSON.
#[test]
fn outputs_that_cannot_be_written_are_refused_before_the_run() {
    let dir = temp_dir("unwritable");
    let at = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    std::fs::create_dir_all(dir.join("folder")).unwrap();
    std::fs::write(dir.join("file"), "keep").unwrap();
    for (args, says) in [
        (vec!["--json", &at("nodir/run.json")], "does not exist"),
        (vec!["--json", &at("folder")], "a folder stands there"),
        (vec!["--samples", &at("file")], "a file stands there"),
        (
            vec!["--json", &at("x"), "--trace", &at("x")],
            "--json and --trace both name",
        ),
        (
            vec!["--samples", &at("s"), "--native", &at("s")],
            "both name",
        ),
    ] {
        let mut argv = vec!["run", "scenarios/e1-straight-high.ron"];
        argv.extend(args.iter().copied());
        let out = feel(&argv);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{argv:?}: {stderr}");
        assert!(stderr.contains(says), "{argv:?}: {stderr}");
        assert!(text(&out.stdout).is_empty(), "{argv:?} ran");
    }
    let mut left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    left.sort();
    assert_eq!(left, ["file", "folder"]);
    assert_eq!(std::fs::read_to_string(dir.join("file")).unwrap(), "keep");
}

/// `inspect`, `import` and `calibrate` check their output files first, as `run` does: exit 2
/// naming the flag (they used to fail after the work, with exit 1).
#[test]
fn other_commands_refuse_an_unwritable_output_first() {
    let dir = temp_dir("unwritable-others");
    let missing = dir.join("nodir/out.json");
    let out_arg = missing.to_str().unwrap();
    for argv in [
        vec![
            "inspect",
            "scenarios/e1-straight-high.ron",
            "--json",
            out_arg,
        ],
        vec!["import", "svg", "plan.svg", "--out", out_arg],
        vec!["calibrate", "imu", "imu.csv", "--out", out_arg],
    ] {
        let out = feel(&argv);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{argv:?}: {stderr}");
        assert!(
            stderr.contains("nodir") && stderr.contains("does not exist"),
            "{argv:?}: {stderr}"
        );
    }
}

/// Commands that fill an output folder refuse a file at `--out` before the work, exit 2
/// naming the flag: `sweep`, `paper` and `anchors` used to run to the end and then fail
/// with exit 1, the results lost.
#[test]
fn folder_outputs_refuse_a_file_first() {
    let dir = temp_dir("out-is-a-file");
    let file = dir.join("taken");
    std::fs::write(&file, "keep").unwrap();
    let out_arg = file.to_str().unwrap();
    for argv in [
        vec!["batch", "scenarios/e1-straight-high.ron", "--seeds", "1"],
        vec!["sweep", "scenarios/sweeps/asa-thresholds.ron"],
        vec![
            "sweep",
            "--characterize",
            "scenarios/sweeps/fig5-characterize.ron",
        ],
        vec!["paper", "--seeds", "1"],
        vec!["merge", "out/none"],
        vec!["anchors", "worlds/office.ron", "--count", "4"],
    ] {
        let mut argv = argv.clone();
        argv.extend(["--out", out_arg]);
        let out = feel(&argv);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{argv:?}: {stderr}");
        assert!(
            stderr.contains("--out") && stderr.contains("a file stands there"),
            "{argv:?}: {stderr}"
        );
        assert!(text(&out.stdout).is_empty(), "{argv:?} ran");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
}

#[test]
fn inspect_names_the_format_and_writes_the_summary_json() {
    use feel_capture::radar::{DetectedPoint, RadarFrame, write_frame};
    let dir = temp_dir("inspect");
    let point = DetectedPoint {
        x_m: 0.5,
        y_m: 2.0,
        z_m: 0.0,
        radial_mps: -0.3,
        side: None,
    };
    let frames: Vec<u8> = [2, 5]
        .iter()
        .flat_map(|&n| {
            write_frame(&RadarFrame {
                points: vec![point; n],
                ..RadarFrame::default()
            })
        })
        .collect();
    let dat = dir.join("radar.dat");
    std::fs::write(&dat, [&b"junk"[..], &frames].concat()).unwrap();
    let json = dir.join("radar.json");
    let out = feel(&[
        "inspect",
        dat.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).starts_with("ti-mmwave-uart\n"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    assert_eq!(v["format"], "ti-mmwave-uart");
    assert_eq!(v["frames"], 2);
    assert_eq!(v["points_per_frame"], serde_json::json!([2, 5]));
    assert_eq!(v["skipped_bytes"], 4);
}

#[test]
fn inspect_of_an_unreadable_capture_exits_2_naming_file_and_line() {
    let dir = temp_dir("inspect-bad");
    let csv = dir.join("uwb_ranges.csv");
    std::fs::write(&csv, "t_us,anchor,range_m,nlos\n1000,0,abc,0\n").unwrap();
    let out = feel(&["inspect", csv.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("uwb_ranges.csv: line 2, field `range_m`: `abc`"),
        "{err}"
    );
    let out = feel(&["inspect", "no/such/capture.dat"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("no/such/capture.dat"));
}

#[test]
fn missing_scenario_and_bad_usage_exit_2() {
    let out = feel(&["run", "no/such/scenario.ron"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("no/such/scenario.ron"));
    let out = feel(&["run"]);
    assert_eq!(out.status.code(), Some(2));
    let out = feel(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
    // A median of no runs, a seed cap of none: usage errors, not "median of 0".
    for args in [
        &["bench", "--repeats", "0"][..],
        &[
            "sweep",
            "--characterize",
            "scenarios/sweeps/fig5-characterize-gated.ron",
            "--until-resolved",
            "--max-seeds",
            "0",
        ],
    ] {
        let out = feel(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(text(&out.stderr).contains("'0'"), "{args:?}");
    }
}

#[test]
fn check_describes_worlds_and_scenarios() {
    let out = feel(&["check", "worlds/office.ron"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).to_lowercase().contains("world"));
    let out = feel(&["check", "scenarios/asa-demo.ron"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).to_lowercase().contains("scenario"));
}

#[test]
fn check_lists_parameters_and_their_origins_and_a_bad_one_exits_2() {
    let out = feel(&["check", "scenarios/e1-straight-high.ron"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("at their defaults"), "{stdout}");
    assert!(!stdout.contains("sensors.uwb.sigma_los_m"), "{stdout}");
    let out = feel(&["check", "--all", "scenarios/e1-straight-high.ron"]);
    let stdout = text(&out.stdout);
    let sigma: Vec<&str> = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("sensors.uwb.sigma_los_m "))
        .unwrap_or_else(|| panic!("{stdout}"))
        .split_whitespace()
        .collect();
    assert_eq!(sigma, ["sensors.uwb.sigma_los_m", "0.05", "default"]);

    let dir = temp_dir("badparam");
    let world = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds/office.ron");
    let path = dir.join("s.ron");
    std::fs::write(
        &path,
        format!(
            "Scenario(world: {:?}, track: Straight(from: (1.5, 4.0), to: (10.5, 4.0)),\n    sensors: (uwb: (sigma_los_m: 0.0)))",
            world.display().to_string()
        ),
    )
    .unwrap();
    let out = feel(&["run", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains(
            "s.ron:2:34: field `sensors.uwb.sigma_los_m`: value 0: allowed: a finite number > 0"
        ),
        "{err}"
    );
}

#[test]
fn bad_batch_and_sweep_arguments_exit_2_with_a_message() {
    let dir = temp_dir("bad-batch");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let scenario = "scenarios/e1-straight-low.ron";
    let plain = dir.join("plain.ron");
    let world = std::fs::canonicalize("worlds/office.ron").unwrap();
    std::fs::write(
        &plain,
        format!(
            "Scenario(world: {:?}, track: Straight(from: (1.5, 4.0), to: (8.0, 4.0)), \
             as_built: None)",
            world.to_str().unwrap()
        ),
    )
    .unwrap();
    let plain = plain.to_str().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["batch", "--out", out], "SCENARIOS"),
        (
            &["batch", scenario, "--sites", "0", "--out", out],
            "--sites 0",
        ),
        (
            &["batch", plain, "--sites", "2", "--out", out],
            "plain.ron: as_built: None",
        ),
        (
            &[
                "sweep",
                "scenarios/sweeps/asa-thresholds.ron",
                "--until-resolved",
            ],
            "--characterize",
        ),
        (&["batch", scenario, "--shard", "3/2", "--out", out], "3/2"),
        (
            &["batch", scenario, "--seeds", "0", "--out", out],
            "--seeds 0",
        ),
    ];
    for (args, needle) in cases {
        let o = feel(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            text(&o.stderr).contains(needle),
            "{args:?}: {}",
            text(&o.stderr)
        );
    }
    let sweep = dir.join("sweep.ron");
    std::fs::write(
        &sweep,
        "Sweep(\n    name: \"x\",\n    scenarios: [\"../s.ron\"],\n    seedz: 2,\n)\n",
    )
    .unwrap();
    let o = feel(&["sweep", sweep.to_str().unwrap(), "--out", out]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("sweep.ron") && err.contains("seedz"), "{err}");
}

#[test]
fn a_batch_killed_with_sigkill_resumes_to_the_same_rows() {
    let dir = temp_dir("kill");
    let (killed, fresh) = (dir.join("killed"), dir.join("fresh"));
    let batch = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "batch",
            "scenarios/e1-straight-low.ron",
            "--seeds",
            "6",
            "--threads",
            "1",
        ];
        args.extend_from_slice(&["--out", out.to_str().unwrap()]);
        args.extend_from_slice(extra);
        args.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_feel"))
        .args(batch(&killed, &[]))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill (SIGKILL) as soon as the first job's result is on disk.
    let jobs = killed.join("jobs");
    let finished = |dir: &Path| {
        std::fs::read_dir(dir).map_or(0, |d| {
            d.filter_map(Result::ok)
                .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                .count()
        })
    };
    let started = std::time::Instant::now();
    while finished(&jobs) == 0 && started.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    let _ = child.wait();
    let kept = finished(&jobs);
    assert!(
        (1..6).contains(&kept),
        "{kept} jobs finished before the kill"
    );

    let resumed = Command::new(env!("CARGO_BIN_EXE_feel"))
        .args(batch(&killed, &["--resume"]))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(resumed.status.success(), "{}", text(&resumed.stderr));
    let stdout = text(&resumed.stdout);
    assert!(stdout.contains(&format!("{kept} already done")), "{stdout}");
    let uninterrupted = Command::new(env!("CARGO_BIN_EXE_feel"))
        .args(batch(&fresh, &[]))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(uninterrupted.status.success());
    for file in ["runs.csv", "summary.csv", "summary.md"] {
        assert_eq!(
            std::fs::read(killed.join(file)).unwrap(),
            std::fs::read(fresh.join(file)).unwrap(),
            "{file}"
        );
    }
}

/// Ctrl-C (SIGINT) during a run: exit 130, and no output left half-written, neither under
/// its own name nor as the hidden temporary file it is written under (a killed run used to
/// leave `.t.csv.tmpPID`, the recording half-written at its own name).
#[cfg(unix)]
#[test]
fn an_interrupted_run_leaves_no_partial_outputs() {
    let dir = temp_dir("interrupted");
    let trace = dir.join("t.csv");
    let mut command = Command::new(env!("CARGO_BIN_EXE_feel"));
    command
        .args(["run", "scenarios/e3-straight-low.ron", "--trace"])
        .arg(&trace)
        .arg("--json")
        .arg(dir.join("s.json"));
    if cfg!(feature = "rerun") {
        command.arg("--rrd").arg(dir.join("r.rrd"));
    }
    let mut child = command
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let listed = || -> Vec<String> {
        std::fs::read_dir(&dir).map_or_else(
            |_| Vec::new(),
            |d| {
                d.filter_map(Result::ok)
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            },
        )
    };
    // Interrupt once the trace is being written.
    let started = std::time::Instant::now();
    while !listed().iter().any(|n| n.starts_with(".t.csv.tmp")) {
        assert!(started.elapsed().as_secs() < 120, "no trace being written");
        assert!(child.try_wait().unwrap().is_none(), "the run ended first");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert_eq!(listed(), Vec::<String>::new());
}

/// What a killed run left of an output (its temporary file, named with a process id that no
/// longer runs) is removed by the next run writing it; a live process's stays.
#[test]
#[cfg(target_os = "linux")]
fn a_killed_runs_temporary_file_goes_with_the_next_run() {
    let dir = temp_dir("stale-temp");
    // Above Linux's largest process id (2²², PID_MAX_LIMIT): no such process.
    let stale = dir.join(".t.csv.tmp4999999");
    let live = dir.join(format!(".t.csv.tmp{}", std::process::id()));
    for f in [&stale, &live] {
        std::fs::write(f, "t_s,x_true_m\n0.000,1.5").unwrap();
    }
    let trace = dir.join("t.csv");
    let out = feel(&[
        "run",
        "scenarios/e3-straight-low.ron",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(trace.is_file());
    assert!(!stale.exists(), "the killed run's temporary file stayed");
    assert!(live.exists(), "a live process's temporary file was removed");
}

/// A capture whose last file cannot be placed (here a folder stands at `radar_match.csv`)
/// fails, naming it, and leaves no manifest behind: the older capture's `capture.ron` is gone
/// before any stream is renamed, so no replay pairs its streams with this run's. It used to
/// be written first, over the older one, beside the older streams.
#[test]
fn a_capture_that_cannot_be_placed_leaves_no_manifest() {
    let dir = temp_dir("capture-unplaced");
    let samples = dir.join("s");
    let run = || {
        feel(&[
            "run",
            "scenarios/e3-straight-low.ron",
            "--samples",
            samples.to_str().unwrap(),
        ])
    };
    assert!(run().status.success());
    assert!(samples.join("capture.ron").is_file());
    std::fs::remove_file(samples.join("radar_match.csv")).unwrap();
    std::fs::create_dir_all(samples.join("radar_match.csv").join("kept")).unwrap();
    let out = run();
    let err = text(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("radar_match.csv"), "{err}");
    let mut left: Vec<String> = std::fs::read_dir(&samples)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        [
            "imu.csv",
            "radar.csv",
            "radar_match.csv",
            "radar_points.csv",
            "truth.csv",
            "uwb.csv",
            "uwb_ranges.csv"
        ]
    );
}

#[test]
fn import_writes_a_world_check_accepts_and_bad_input_exits_2() {
    let dir = temp_dir("import");
    // A 12 × 10 P2 map: a wall around a free room with a 2 × 2 pillar, origin off zero.
    let mut pgm = String::from("P2\n# test\n12 10\n255\n");
    for r in 0..10 {
        let row: Vec<&str> = (0..12)
            .map(|c| {
                let wall = r == 0 || r == 9 || c == 0 || c == 11;
                let pillar = (4..6).contains(&r) && (5..7).contains(&c);
                if wall || pillar { "0" } else { "254" }
            })
            .collect();
        pgm.push_str(&row.join(" "));
        pgm.push('\n');
    }
    std::fs::write(dir.join("map.pgm"), pgm).unwrap();
    let yaml = dir.join("map.yaml");
    std::fs::write(
        &yaml,
        "image: map.pgm\nresolution: 0.25\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n",
    )
    .unwrap();
    let out_ron = dir.join("site.ron");
    let out = feel(&[
        "import",
        "ros-map",
        yaml.to_str().unwrap(),
        "--out",
        out_ron.to_str().unwrap(),
        // The pillar in the map frame: x 0.25–0.75, y 3.0–3.5 m; corners in either order.
        "--region",
        "0.8,3.6,0.2,2.9=Metal",
        "--region",
        "-5,-5,-4,-4=Glass",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("room 4 × 3.5 m") && stdout.contains("12 obstacles (12 wall)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("map frame (X, Y) = (x − 1.5000, y + 1.5000)"),
        "{stdout}"
    );
    let out = feel(&["check", out_ron.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("no UWB anchors"));
    // The map's own files are never written over (its YAML was replaced by the world).
    for input in ["map.yaml", "map.pgm"] {
        let path = dir.join(input);
        let before = std::fs::read(&path).unwrap();
        let yaml_arg = yaml.to_str().unwrap();
        let out = feel(&[
            "import",
            "ros-map",
            yaml_arg,
            "--out",
            path.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{input}");
        assert!(text(&out.stderr).contains("that is the input"), "{input}");
        assert_eq!(std::fs::read(&path).unwrap(), before, "{input}");
    }
    let world = std::fs::read_to_string(&out_ron).unwrap();
    assert_eq!(world.matches("material: Metal").count(), 4, "{world}");
    assert_eq!(world.matches("material: Concrete").count(), 8, "{world}");

    // Bad input: exit status 2 and the place in the message.
    let fails = |args: &[&str]| {
        let out = feel(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        text(&out.stderr)
    };
    let out_arg = out_ron.to_str().unwrap();
    std::fs::write(
        &yaml,
        "image: map.pgm\nresolution: fine\norigin: [0, 0, 0]\n",
    )
    .unwrap();
    let err = fails(&[
        "import",
        "ros-map",
        yaml.to_str().unwrap(),
        "--out",
        out_arg,
    ]);
    assert!(err.contains("map.yaml:2"), "{err}");
    let svg = dir.join("plan.svg");
    std::fs::write(
        &svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"2m\" viewBox=\"0 0 200 100\">\n<path id=\"arc\" d=\"M 0 0 A 5 5 0 0 1 10 10\"/>\n</svg>",
    )
    .unwrap();
    let err = fails(&["import", "svg", svg.to_str().unwrap(), "--out", out_arg]);
    assert!(
        err.contains("plan.svg:2") && err.contains("id=\"arc\"") && err.contains("`A`"),
        "{err}"
    );
    let err = fails(&[
        "import",
        "svg",
        svg.to_str().unwrap(),
        "--out",
        out_arg,
        "--material",
        "Cheese",
    ]);
    assert!(err.contains("Cheese"), "{err}");
}

/// `feel sweep --shard I/3` (and with `--characterize`) over the real simulator, merged with
/// `feel merge`: the files of the unsharded command, byte for byte; a batch mixed in is
/// refused with exit status 2.
#[test]
fn sharded_sweeps_merge_into_the_unsharded_files() {
    let dir = temp_dir("sweep-shards");
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/e1-straight-high.ron");
    let scenario = format!("{:?}", scenario.display().to_string());
    let sweep = dir.join("tiny.ron");
    std::fs::write(
        &sweep,
        format!(
            "Sweep(\n    scenarios: [{scenario}],\n    seeds: 2,\n    fixed: (uwb_hz: [5.0, 10.0], radar_hz: [16.0]),\n    budget: (rmse_m: 0.2),\n)\n"
        ),
    )
    .unwrap();
    let fig5 = dir.join("tiny-fig5.ron");
    std::fs::write(
        &fig5,
        format!(
            "Characterize(\n    scenarios: [{scenario}],\n    seeds: 2,\n    uwb_hz: [5.0, 10.0],\n    radar_hz: [16.0, 130.0],\n)\n"
        ),
    )
    .unwrap();
    let path = |p: &Path| p.to_str().unwrap().to_owned();
    let cases: [(&Path, &[&str], &[&str]); 2] = [
        (
            &sweep,
            &[],
            &["points.csv", "pareto.csv", "pareto.png", "recommended.ron"],
        ),
        (
            &fig5,
            &["--characterize"],
            &["characterize.csv", "fig5.png", "asa.ron"],
        ),
    ];
    for (file, flags, outputs) in cases {
        let name = file.file_stem().unwrap().to_str().unwrap();
        let run = |out: &Path, extra: &[&str]| {
            let mut args = vec!["sweep".to_owned(), path(file), "--out".into(), path(out)];
            args.extend(flags.iter().chain(extra).map(|s| (*s).to_owned()));
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = feel(&args);
            assert!(o.status.success(), "{args:?}: {}", text(&o.stderr));
            text(&o.stdout)
        };
        let whole = dir.join(format!("{name}-whole"));
        let printed = run(&whole, &[]);
        let shards: Vec<_> = (0..3).map(|i| dir.join(format!("{name}-s{i}"))).collect();
        for (i, shard) in shards.iter().enumerate() {
            let stdout = run(shard, &["--shard", &format!("{i}/3"), "--resume"]);
            assert!(stdout.contains("2 run now"), "{stdout}");
        }
        let merged = dir.join(format!("{name}-merged"));
        let mut args = vec!["merge".to_owned(), "--out".into(), path(&merged)];
        args.extend(shards.iter().map(|s| path(s)));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = feel(&args);
        assert!(o.status.success(), "{}", text(&o.stderr));
        assert_eq!(
            text(&o.stdout).replace(&path(&merged), "OUT"),
            printed.replace(&path(&whole), "OUT")
        );
        for f in outputs {
            assert!(
                std::fs::read(whole.join(f)).unwrap() == std::fs::read(merged.join(f)).unwrap(),
                "{name}: {f} differs"
            );
        }
    }
    let batch = dir.join("batch");
    let o = feel(&[
        "batch",
        "scenarios/e1-straight-high.ron",
        "--seeds",
        "1",
        "--out",
        &path(&batch),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = feel(&[
        "merge",
        "--out",
        &path(&dir.join("mixed")),
        &path(&batch),
        &path(&dir.join("tiny-s0")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("holds a sweep of"),
        "{}",
        text(&o.stderr)
    );
    let o = feel(&[
        "sweep",
        &path(&fig5),
        "--characterize",
        "--until-resolved",
        "--shard",
        "0/2",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
}

#[test]
fn calibrate_uwb_writes_the_parameter_file_and_bad_input_exits_2() {
    use feel_capture::uwb::{LecAnchor, LecLine, write_lec_line};
    let dir = temp_dir("calibrate-uwb");
    // One anchor 5 m away, ranges 4.98, 5.00, 5.02 m in turn: residual σ √(2/3)·2 cm =
    // 1.63 cm, less the cm print and the model's 4.69 mm quantum (Sheppard): 1.60 cm.
    let lines: String = (0..300u64)
        .map(|k| {
            write_lec_line(&LecLine {
                t_us: k * 100_000,
                anchors: vec![LecAnchor {
                    id: 0x1A01,
                    position_mm: [5000, 0, 0],
                    distance_mm: 4980 + 20 * (k % 3) as i32,
                }],
                position: None,
            })
        })
        .collect();
    let log = dir.join("a.lec");
    std::fs::write(&log, lines).unwrap();
    let params = dir.join("uwb.ron");
    let calibrate_into = |into: &Path| {
        feel(&[
            "calibrate",
            "uwb",
            log.to_str().unwrap(),
            "--tag",
            "0,0,0",
            "--out",
            into.to_str().unwrap(),
        ])
    };
    let out = calibrate_into(&params);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("1A01 bias at 5.00 m"), "{stdout}");
    let file = std::fs::read_to_string(&params).unwrap();
    assert!(file.contains("    uwb: (\n"), "{file}");
    assert!(file.contains("sigma_los_m: 0.016"), "{file}");
    // Into a file that is not a parameter file: exit 2, the file as it was.
    let other = dir.join("notes.ron");
    std::fs::write(&other, "[1, 2]\n").unwrap();
    let out = calibrate_into(&other);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("notes.ron: not a parameter file"));
    assert_eq!(std::fs::read_to_string(&other).unwrap(), "[1, 2]\n");
    // Into the file again: one UWB section still.
    assert!(calibrate_into(&params).status.success());
    let again = std::fs::read_to_string(&params).unwrap();
    assert_eq!(again.matches("    uwb: (\n").count(), 1, "{again}");
    // No tag position: exit 2, naming the capture.
    let out = feel(&["calibrate", "uwb", log.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("a.lec: no tag position"),
        "{}",
        text(&out.stderr)
    );
    // A bad row of an IMU log: exit 2 with file and line.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "t_us,accel_fs_g,gyro_fs_dps,regs\n0,2,250,00\n").unwrap();
    let out = feel(&["calibrate", "imu", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("bad.csv: line 2, field `regs`"), "{err}");
}

/// A raw register CSV of the MPU6050 model (defaults, 100 Hz, DLPF_CFG 5, ±2 g, ±250 °/s,
/// +1 g on z) over `seconds`, at rest but turning at `rate_dps` during `turn_s` (start, end).
fn imu_capture(seconds: u64, rate_dps: f64, turn_s: (f64, f64)) -> String {
    use feel_capture::imu::{AccelRange, GyroRange, RawSample, write_raw_csv};
    use feel_sensors::GroundTruth;
    use feel_sensors::imu::{Mpu6050, Mpu6050Params};
    use feel_sim::io::native::raw_sample;
    let p = Mpu6050Params {
        sample_rate_hz: 100.0,
        dlpf_cfg: 5,
        ..Mpu6050Params::default()
    };
    let mut model = Mpu6050::new(p, 7).unwrap();
    let samples: Vec<RawSample> = (0..seconds * 100)
        .map(|k| {
            let t = k as f64 / 100.0;
            let turning = (turn_s.0..turn_s.1).contains(&t);
            let s = model.sample(&GroundTruth {
                yaw_rate_radps: if turning { rate_dps.to_radians() } else { 0.0 },
                ..GroundTruth::at_rest(k * 10_000)
            });
            raw_sample(&s, AccelRange::G2, GyroRange::Dps250)
        })
        .collect();
    write_raw_csv(&samples)
}

/// `feel calibrate imu --out` into a parameter file with a hand-written `imu` section replaces
/// the fields it determines and keeps the rest (it used to replace the whole section), and
/// says which; a log in which the IMU moves is refused, exit 2, naming the file, the time and
/// the change (it used to give noise figures of the motion), and its still part calibrates
/// with `--from`/`--to`.
#[test]
fn calibrate_imu_keeps_the_fields_it_does_not_fit_and_refuses_a_moving_log() {
    let dir = temp_dir("calibrate-imu");
    let still = dir.join("still.csv");
    std::fs::write(&still, imu_capture(120, 0.0, (0.0, 0.0))).unwrap();
    let params = dir.join("aiv.ron");
    let hand = "// my AIV, by hand\n(\n    imu: (\n        // our mount\n        accel_range: G4,\n        accel_noise_ug_rthz: 450.0,\n        gyro_g_sensitivity_dps_per_g: 0.2,\n    ),\n    uwb: (sigma_los_m: 0.1),\n)\n";
    std::fs::write(&params, hand).unwrap();
    let calibrate = |capture: &Path, window: &[&str]| {
        let mut args = vec![
            "calibrate",
            "imu",
            capture.to_str().unwrap(),
            "--dlpf",
            "5",
            "--out",
            params.to_str().unwrap(),
        ];
        args.extend(window);
        feel(&args)
    };
    let out = calibrate(&still, &[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains(
            "\n  imu section: replaced accel_noise_ug_rthz (was 450.0); added accel_offset_mg, \
             gyro_noise_dps_rthz, gyro_offset_dps; kept as written: accel_range, \
             gyro_g_sensitivity_dps_per_g\n"
        ),
        "{stdout}"
    );
    let file = std::fs::read_to_string(&params).unwrap();
    for kept in [
        "// my AIV, by hand\n",
        "        // our mount\n        accel_range: G4,\n",
        "        gyro_g_sensitivity_dps_per_g: 0.2,\n",
        "    uwb: (sigma_los_m: 0.1),\n",
    ] {
        assert!(file.contains(kept), "{kept:?} lost:\n{file}");
    }
    assert!(!file.contains("450.0"), "{file}");
    assert_eq!(file.matches("accel_noise_ug_rthz").count(), 1, "{file}");

    // A quarter turn at 30 °/s from 60 s to 63 s: exit 2, the file left as it was.
    let moving = dir.join("turned.csv");
    std::fs::write(&moving, imu_capture(120, 30.0, (60.0, 63.0))).unwrap();
    let out = calibrate(&moving, &[]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("turned.csv: the IMU moves between t = 60.0")
            && err.contains("the mean of gz over 1 s changes by")
            && err.contains("more than the 0.141 °/s")
            && err.contains("with --from and --to"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&params).unwrap(), file);

    // Its still first minute calibrates; a window without samples, or backwards, is refused.
    let out = calibrate(&moving, &["--to", "59"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for (window, why) in [
        (
            ["--from", "500"],
            "turned.csv: no samples from t = 500 s on (the log runs from t = 0.00 s to 119.99 s)",
        ),
        (
            ["--to", "0"],
            "--from 0 --to 0: --from must come before --to",
        ),
    ] {
        let out = calibrate(&moving, &window);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(why), "{err}");
    }
}

/// `feel anchors` on a small room: the maps, the CSV and a world copy that `feel check`
/// accepts with the proposed anchors; bad input exits 2 naming the file, line or option.
#[test]
fn anchors_plans_a_layout_writes_the_maps_and_bad_input_exits_2() {
    let dir = temp_dir("anchors");
    let world = dir.join("room.ron");
    std::fs::write(
        &world,
        "// a test room\nWorld(\n    size: (6.0, 4.0),\n    obstacles: [\n        (shape: Box(size: (1.0, 0.5)), at: (3.0, 2.0), material: Metal),\n    ],\n    anchors: [],\n)\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = feel(&[
        "anchors",
        world.to_str().unwrap(),
        "--count",
        "4",
        "--grid",
        "0.5",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("| planned | 4 |"), "{stdout}");
    for f in [
        "planned-error.png",
        "planned-gdop.png",
        "planned-los.png",
        "maps.csv",
    ] {
        assert!(out_dir.join(f).exists(), "{f}: {stdout}");
    }
    let copy = out_dir.join("room-planned.ron");
    let written = std::fs::read_to_string(&copy).unwrap();
    assert!(written.starts_with("// a test room\nWorld("), "{written}");
    let out = feel(&["check", copy.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("4 UWB anchors"));

    let fails = |args: &[&str]| {
        let out = feel(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        text(&out.stderr)
    };
    let w = world.to_str().unwrap();
    assert!(fails(&["anchors", w, "--count", "2"]).contains("--count"));
    assert!(fails(&["anchors", w, "--count", "4", "--grid", "0"]).contains("--grid"));
    // The input world keeps its surveyed anchors: it is never the copy.
    let before = std::fs::read(&world).unwrap();
    let err = fails(&["anchors", w, "--count", "4", "--world-out", w]);
    assert!(
        err.contains("--world-out") && err.contains("input world"),
        "{err}"
    );
    assert_eq!(std::fs::read(&world).unwrap(), before);
    let bad = dir.join("bad.ron");
    std::fs::write(
        &bad,
        "World(\n    size: (6.0, 4.0),\n    anchors: [(1.0, x)],\n)\n",
    )
    .unwrap();
    let err = fails(&["anchors", bad.to_str().unwrap(), "--count", "4"]);
    assert!(err.contains("bad.ron:3"), "{err}");
    let lap = dir.join("lap.ron");
    std::fs::write(
        &lap,
        "Scenario(world: \"room.ron\", track: Straight(from: (1.0, 1.0), to: (9.0, 1.0)))",
    )
    .unwrap();
    let err = fails(&[
        "anchors",
        w,
        "--count",
        "4",
        "--track",
        lap.to_str().unwrap(),
    ]);
    assert!(err.contains("lap.ron") && err.contains("`track`"), "{err}");
}
