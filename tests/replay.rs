//! `feel replay` end to end: a run's own captures replayed through the same fusion, ASA's
//! "what if" on a maximum-rate capture, and bad captures.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]

mod common;

use std::path::{Path, PathBuf};

use common::{feel, json, ok, rmse, temp_dir, text};

/// The repository's root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Rows of a trace CSV: the estimate's (x, y), m, and the rates.
fn trace(path: &Path) -> Trace {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[4].parse().unwrap(),
                f[5].parse().unwrap(),
                format!("{},{}", f[7], f[8]),
            )
        })
        .collect()
}

/// Trace rows: the estimate's x, y, m, and the rates as printed.
type Trace = Vec<(f64, f64, String)>;

/// A run and its replay: the summaries and the traces.
struct Pair {
    run: serde_json::Value,
    replay: serde_json::Value,
    run_trace: Trace,
    replay_trace: Trace,
}

/// A run of `scenario` with its samples in `dir/samples`, its trace and summary; then the
/// replay of `dir/samples/capture.ron` with its trace and summary.
fn run_and_replay(dir: &Path, scenario: &Path) -> Pair {
    let p = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    ok(&[
        "run",
        scenario.to_str().unwrap(),
        "--samples",
        &p("samples"),
        "--trace",
        &p("run.csv"),
        "--json",
        &p("run.json"),
    ]);
    let table = ok(&[
        "replay",
        &p("samples/capture.ron"),
        "--trace",
        &p("replay.csv"),
        "--json",
        &p("replay.json"),
    ]);
    // A recording has no track, speed or collisions to report: the header says what was
    // replayed and for how long.
    let header = table.lines().take(2).collect::<Vec<_>>().join("\n");
    assert!(
        header.starts_with("replay ")
            && header.contains("s of capture in")
            && !header.contains("km/h")
            && !header.contains("collision"),
        "{header}"
    );
    Pair {
        run: json(&dir.join("run.json")),
        replay: json(&dir.join("replay.json")),
        run_trace: trace(&dir.join("run.csv")),
        replay_trace: trace(&dir.join("replay.csv")),
    }
}

/// The `--samples` files round to 0.1 mm (positions), 1 µm/s² and 0.1 µrad/s (IMU), 10⁻⁶ in
/// the variances; the trace prints the estimate to 0.1 mm. A replay that fused the same
/// samples differs from the run by those roundings only: each trace coordinate by at most
/// 0.05 mm of rounding on either side plus what the input rounding moves the estimate (the
/// EKF's gain is below 1, so at most the 0.05 mm of a fix's rounding): 0.15 mm per
/// coordinate. The RMSE (full precision in the JSON) moves by no more than the estimates: 0.1
/// mm. Energy and sample counts are exact: the same samples at the same rates.
const TRACE_TOLERANCE_M: f64 = 0.15e-3;
const RMSE_TOLERANCE_M: f64 = 0.1e-3;

fn assert_reproduced(pair: &Pair) {
    let Pair {
        run,
        replay,
        run_trace,
        replay_trace,
    } = pair;
    assert_eq!(run_trace.len(), replay_trace.len());
    for (i, (a, b)) in run_trace.iter().zip(replay_trace).enumerate() {
        assert!(
            (a.0 - b.0).abs() <= TRACE_TOLERANCE_M && (a.1 - b.1).abs() <= TRACE_TOLERANCE_M,
            "trace row {}: run ({}, {}), replay ({}, {})",
            i + 2,
            a.0,
            a.1,
            b.0,
            b.1
        );
        assert_eq!(a.2, b.2, "trace row {}: rates", i + 2);
    }
    for (a, b) in rmse(run).iter().zip(rmse(replay)) {
        assert!(
            (a - b).abs() <= RMSE_TOLERANCE_M,
            "RMSE run {a}, replay {b}"
        );
    }
    assert_eq!(run["samples"], replay["samples"]);
    let (e_run, e_replay) = (&run["energy"], &replay["energy"]);
    for key in ["uwb_j", "radar_j", "sensing_j", "fixed_rate_sensing_j"] {
        let (a, b) = (
            e_run[key].as_f64().unwrap(),
            e_replay[key].as_f64().unwrap(),
        );
        assert!(
            (a - b).abs() <= 1e-9 * a.abs(),
            "{key}: run {a}, replay {b}"
        );
    }
    assert_eq!(replay["replay"]["has_truth"], true);
}

#[test]
fn a_runs_samples_replay_to_its_estimates() {
    let dir = temp_dir("replay-samples");
    let result = run_and_replay(&dir, &root().join("scenarios/e1-straight-high.ron"));
    assert_reproduced(&result);
}

#[test]
fn an_asa_runs_samples_replay_with_asa_taking_exactly_the_samples_the_run_took() {
    // ASA's clocks in the replay fire where the run's did, and take the sample measured there.
    let dir = temp_dir("replay-asa");
    let result = run_and_replay(&dir, &root().join("scenarios/asa-demo.ron"));
    assert_reproduced(&result);
    assert!(result.run["energy"]["sensing_saving"].as_f64().unwrap() > 0.0);
}

/// `asa-demo.ron` with ASA off (the parts at their maximum rates), its world named from
/// `dir`.
fn max_rate_scenario(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/asa-demo.ron")).unwrap();
    let (start, end) = (
        text.find("    asa: Some((").unwrap(),
        text.find("    )),\n").unwrap(),
    );
    let world = root().join("worlds/office.ron");
    let text = format!("{}    asa: None,\n{}", &text[..start], &text[end + 9..])
        .replace("../worlds/office.ron", world.to_str().unwrap());
    let path = dir.join("max-rate.ron");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn what_if_asa_on_a_max_rate_capture_saves_what_a_simulated_asa_run_saves() {
    // Per seed: the max-rate run with its samples, the simulated ASA run, and the replay of
    // the max-rate samples with ASA on (the what-if). Energy: both runs' ASA see nearly the
    // same heading changes and distances, so they choose the same rates but for periods
    // decided differently; one period T decided differently moves the saving by at most
    // T · P_max / E_max = T / t_run (P_max the sensing power at maximum rates): the tolerance.
    //
    // RMSE: the two differ in which samples they fuse (the simulated run measures at its
    // clock's instants, the what-if takes the latest recorded sample, up to one capture
    // period older), so their noise differs: the test is paired over seeds, the mean of
    // (what-if change − simulated change) within 3 standard errors of 0 (99.7 % if they
    // agree on average).
    let dir = temp_dir("replay-what-if");
    let max_rate = max_rate_scenario(&dir);
    let asa = root().join("scenarios/asa-demo.ron");
    let mut differences = Vec::new();
    for seed in ["1", "2", "3", "4"] {
        let p = |name: &str| {
            dir.join(format!("{name}-{seed}"))
                .to_str()
                .unwrap()
                .to_owned()
        };
        let args = |scenario: &Path, out: &str| {
            vec![
                "run".to_owned(),
                scenario.to_str().unwrap().to_owned(),
                "--seed".into(),
                seed.into(),
                "--json".into(),
                p(out),
            ]
        };
        let mut run_max = args(&max_rate, "max.json");
        run_max.extend(["--samples".into(), p("samples")]);
        ok(&run_max.iter().map(String::as_str).collect::<Vec<_>>());
        let run_asa = args(&asa, "asa.json");
        ok(&run_asa.iter().map(String::as_str).collect::<Vec<_>>());
        let capture = format!("{}/capture.ron", p("samples"));
        ok(&[
            "replay",
            &capture,
            "--fusion",
            asa.to_str().unwrap(),
            "--json",
            &p("what-if.json"),
        ]);
        let (max, sim, what_if) = (
            json(Path::new(&p("max.json"))),
            json(Path::new(&p("asa.json"))),
            json(Path::new(&p("what-if.json"))),
        );
        let saving = |j: &serde_json::Value| j["energy"]["sensing_saving"].as_f64().unwrap();
        let period_share = 1.0 / sim["sim_time_s"].as_f64().unwrap();
        assert!(saving(&sim) > period_share, "ASA saves something here");
        assert!(
            (saving(&sim) - saving(&what_if)).abs() <= period_share,
            "seed {seed}: saving simulated {}, what-if {}",
            saving(&sim),
            saving(&what_if)
        );
        let primary = |j: &serde_json::Value| rmse(j)[0];
        differences.push((primary(&what_if) - primary(&max)) - (primary(&sim) - primary(&max)));
    }
    let n = differences.len() as f64;
    let mean = differences.iter().sum::<f64>() / n;
    let sd = (differences.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(
        mean.abs() <= 3.0 * sd / n.sqrt(),
        "RMSE change what-if − simulated: mean {mean} m, sd {sd} m over {n} seeds: {differences:?}"
    );
}

/// A capture of `scenario`'s samples in `dir/samples`, its manifest's path.
fn samples_capture(dir: &Path) -> PathBuf {
    let samples = dir.join("samples");
    ok(&[
        "run",
        root()
            .join("scenarios/e1-straight-high.ron")
            .to_str()
            .unwrap(),
        "--samples",
        samples.to_str().unwrap(),
    ]);
    samples.join("capture.ron")
}

#[test]
fn a_bad_capture_file_exits_2_naming_the_manifest_the_file_and_its_line() {
    let dir = temp_dir("replay-bad");
    let capture = samples_capture(&dir);
    let imu = dir.join("samples/imu.csv");
    let original = std::fs::read_to_string(&imu).unwrap();
    let mut lines: Vec<String> = original.lines().map(str::to_owned).collect();
    lines[4] = "4000,0.1,abc,0.0".into();
    std::fs::write(&imu, lines.join("\n") + "\n").unwrap();
    let out = feel(&["replay", capture.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(
        err.contains("capture.ron: field `imu`")
            && err.contains("imu.csv: line 5, field `ay_mps2`: `abc`"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");

    std::fs::write(&imu, original).unwrap();
    std::fs::remove_file(dir.join("samples/radar.csv")).unwrap();
    let err = text(&feel(&["replay", capture.to_str().unwrap()]).stderr);
    assert!(
        err.contains("capture.ron: field `radar.file`") && err.contains("radar.csv"),
        "{err}"
    );
}

#[test]
fn a_capture_with_gaps_is_replayed_and_the_gaps_reported() {
    let dir = temp_dir("replay-gaps");
    let capture = samples_capture(&dir);
    // 50 ms of the IMU (rows 3001–3050: 3.000–3.049 s) and 0.3 s of the UWB fixes lost.
    let cut = |name: &str, keep: &dyn Fn(usize) -> bool| {
        let path = dir.join("samples").join(name);
        let text = std::fs::read_to_string(&path).unwrap();
        let kept: Vec<&str> = text
            .lines()
            .enumerate()
            .filter(|&(i, _)| keep(i))
            .map(|(_, l)| l)
            .collect();
        std::fs::write(&path, kept.join("\n") + "\n").unwrap();
    };
    cut("imu.csv", &|i| !(3001..=3050).contains(&i));
    cut("uwb.csv", &|i| !(40..=42).contains(&i));
    // Without the ranges, whose cycles would fill the UWB gap with fix-less measurements.
    let manifest = std::fs::read_to_string(&capture).unwrap();
    std::fs::write(
        &capture,
        manifest.replace("    uwb_ranges: (file: \"uwb_ranges.csv\"),\n", ""),
    )
    .unwrap();
    let out = dir.join("replay.json");
    let table = ok(&[
        "replay",
        capture.to_str().unwrap(),
        "--json",
        out.to_str().unwrap(),
    ]);
    let report = &json(&out)["replay"];
    // The 50 lost IMU samples: 50 ticks held the last one.
    assert_eq!(report["imu_held_ticks"], 50, "{table}");
    let stream = |name: &str| {
        report["streams"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["stream"] == name)
            .unwrap()
            .clone()
    };
    assert_eq!(stream("imu")["timeline"]["gaps"], 1);
    assert!(
        (stream("imu")["timeline"]["longest_interval_s"]
            .as_f64()
            .unwrap()
            - 0.051)
            .abs()
            < 1e-9
    );
    assert_eq!(stream("uwb")["timeline"]["gaps"], 1);
    assert!(table.contains("50 tick(s) without a new sample"), "{table}");
}

#[test]
fn without_ground_truth_the_replay_scores_nothing_and_reports_consistency() {
    let dir = temp_dir("replay-no-truth");
    let capture = samples_capture(&dir);
    let with = dir.join("with.json");
    ok(&[
        "replay",
        capture.to_str().unwrap(),
        "--json",
        with.to_str().unwrap(),
    ]);
    let manifest = std::fs::read_to_string(&capture).unwrap();
    let bare = dir.join("samples/bare.ron");
    std::fs::write(
        &bare,
        manifest.replace("    truth: (file: \"truth.csv\"),\n", ""),
    )
    .unwrap();
    let (without, trace_path) = (dir.join("without.json"), dir.join("without.csv"));
    let table = ok(&[
        "replay",
        bare.to_str().unwrap(),
        "--json",
        without.to_str().unwrap(),
        "--trace",
        trace_path.to_str().unwrap(),
    ]);
    assert!(table.contains("no ground truth"), "{table}");
    let (with, without) = (json(&with), json(&without));
    assert_eq!(without["replay"]["has_truth"], false);
    assert!(rmse(&without).iter().all(|&r| r == 0.0));
    // The consistency measures do not read the truth: the same with and without it.
    assert_eq!(
        with["replay"]["consistency"],
        without["replay"]["consistency"]
    );
    let nis = without["replay"]["consistency"]["nis"].as_array().unwrap();
    // Every UWB fix after the calibration is one NIS of the primary (FEEL fuses both).
    let fixes_after_calibration = std::fs::read_to_string(dir.join("samples/uwb.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| l.split(',').next().unwrap().parse::<u64>().unwrap() >= 1_000_000)
        .count() as u64;
    assert_eq!(nis[0]["fixes"].as_u64().unwrap(), fixes_after_calibration);
    // χ²(2) bounds: −2 ln(0.975) and −2 ln(0.025).
    let bounds = nis[0]["bounds"].as_array().unwrap();
    assert!((bounds[0].as_f64().unwrap() - 0.050_635_616).abs() < 1e-8);
    assert!((bounds[1].as_f64().unwrap() - 7.377_758_908).abs() < 1e-8);
    // The trace's truth columns are empty.
    let row = std::fs::read_to_string(&trace_path).unwrap();
    let second: Vec<&str> = row.lines().nth(1).unwrap().split(',').collect();
    assert_eq!((second[1], second[6]), ("", ""));
}
