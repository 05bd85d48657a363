//! Batch machinery with a deterministic stand-in for the simulator: thread-count and shard
//! invariance, resumption after an interrupted batch, the confidence intervals, bad arguments.
#![allow(
    clippy::unwrap_used,
    reason = "test helpers outside #[test] functions: a failed setup is a failed test"
)]

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use feel_sim::run::summary::{
    EnergySummary, EstimatorSummary, LatencySummary, RunSummary, SampleCounts,
};
use feel_sim::study::batch::{
    BatchError, BatchOptions, Job, NoProgress, Progress, Shard, job_seed, merge, plan_jobs,
    run_batch,
};

/// A fresh, empty directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("batch")
        .join(name);
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// A stand-in for a simulator run: every number derives from the job's seed, except the wall
/// time, which differs on every call (as a real run's does).
fn fake_run(job: &Job, wall_clock: &AtomicU64) -> RunSummary {
    let u = |k: u64| ((job.seed >> (8 * k)) & 0xFF) as f64 / 255.0;
    let wall = wall_clock.fetch_add(1, Ordering::Relaxed) as f64 + 1.0;
    let estimator = |name: &str, scale: f64| EstimatorSummary {
        name: name.into(),
        rmse_m: scale * (0.05 + 0.02 * u(0)),
        max_error_m: scale * (0.15 + 0.05 * u(1)),
        p95_error_m: scale * (0.1 + 0.03 * u(2)),
        step_ns: 1000.0 + wall,
        rejected_steps: 0,
    };
    let sensing_j = 20.0 + 4.0 * u(3);
    RunSummary {
        scenario: job.scenario_name.clone(),
        world: "office".into(),
        track: "straight".into(),
        speed_kmh: 4.0,
        seed: job.seed,
        sim_time_s: 9.0,
        wall_time_s: wall,
        realtime_factor: 9.0 / wall,
        collisions: (job.seed % 3) as u32,
        track_completed: !job.seed.is_multiple_of(7),
        estimators: vec![
            estimator("feel", 1.0),
            estimator("imu_uwb", 2.2),
            estimator("imu_radar", 2.0),
        ],
        energy: EnergySummary {
            imu_j: 0.1,
            uwb_j: 6.0,
            radar_j: sensing_j - 6.1,
            sensing_j,
            system_j: sensing_j + 14.0,
            fixed_rate_sensing_j: 24.0,
            sensing_saving: 1.0 - sensing_j / 24.0,
            mean_sensing_power_w: sensing_j / 9.0,
        },
        samples: SampleCounts {
            imu: 9000,
            uwb: 90 - job.seed % 5,
            radar: 1170 - job.seed % 11,
        },
        latency_ms: LatencySummary {
            mean: 3.1,
            p99: 4.0,
        },
        faults: vec![],
        site: job.site.unwrap_or(0),
        safety: None,
    }
}

/// Two scenarios, given in reverse name order (the outputs must sort them).
fn jobs(seeds: u32) -> Vec<Job> {
    plan_jobs(
        &[
            ("scenarios/e2.ron".into(), "e2-race-low".into()),
            ("scenarios/e1.ron".into(), "e1-straight-high".into()),
        ],
        seeds,
        None,
    )
    .unwrap()
}

fn opts(out: &Path, threads: usize, shard: Option<Shard>, resume: bool) -> BatchOptions {
    BatchOptions {
        threads,
        out_dir: out.to_path_buf(),
        shard,
        resume,
    }
}

/// Runs a batch with the fake simulator; returns the number of runs it made.
fn batch(jobs: &[Job], opts: &BatchOptions) -> Result<u64, BatchError> {
    let clock = AtomicU64::new(0);
    let calls = AtomicU64::new(0);
    run_batch(jobs, opts, &NoProgress, |job| {
        calls.fetch_add(1, Ordering::Relaxed);
        Ok(fake_run(job, &clock))
    })?;
    Ok(calls.load(Ordering::Relaxed))
}

/// A [`Progress`] that counts its calls.
#[derive(Default)]
struct Counting {
    start: std::sync::Mutex<Option<(u64, u64)>>,
    done: AtomicU64,
    failed: AtomicU64,
    finished: AtomicU64,
}

impl Progress for Counting {
    fn start(&self, total: u64, skipped: u64) {
        *self.start.lock().unwrap() = Some((total, skipped));
    }
    fn job_done(&self, _job: &Job, _summary: &RunSummary) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }
    fn job_failed(&self, _job: &Job, _error: &str) {
        self.failed.fetch_add(1, Ordering::Relaxed);
    }
    fn finish(&self) {
        self.finished.fetch_add(1, Ordering::Relaxed);
    }
}

impl Counting {
    /// (start arguments, jobs done, jobs failed, finish calls).
    fn counts(&self) -> (Option<(u64, u64)>, u64, u64, u64) {
        (
            *self.start.lock().unwrap(),
            self.done.load(Ordering::Relaxed),
            self.failed.load(Ordering::Relaxed),
            self.finished.load(Ordering::Relaxed),
        )
    }
}

fn read(dir: &Path, file: &str) -> String {
    fs::read_to_string(dir.join(file)).unwrap()
}

/// The files that must be byte-identical between equivalent batches.
const EXACT: [&str; 3] = ["runs.csv", "summary.csv", "summary.md"];

/// runs.jsonl with the wall-clock fields removed, line by line.
fn jsonl_without_wall_time(dir: &Path) -> Vec<serde_json::Value> {
    read(dir, "runs.jsonl")
        .lines()
        .map(|line| {
            let mut v: serde_json::Value = serde_json::from_str(line).unwrap();
            let o = v.as_object_mut().unwrap();
            assert!(o.remove("wall_time_s").is_some());
            assert!(o.remove("realtime_factor").is_some());
            for e in o["estimators"].as_array_mut().unwrap() {
                assert!(e.as_object_mut().unwrap().remove("step_ns").is_some());
            }
            v
        })
        .collect()
}

fn assert_same_outputs(a: &Path, b: &Path) {
    for file in EXACT {
        assert_eq!(read(a, file), read(b, file), "{file} differs");
    }
    assert_eq!(jsonl_without_wall_time(a), jsonl_without_wall_time(b));
}

#[test]
fn runs_csv_rows_are_sorted_and_seeded_by_name_and_index() {
    let dir = scratch("layout");
    assert_eq!(batch(&jobs(3), &opts(&dir, 2, None, false)).unwrap(), 6);
    let csv = read(&dir, "runs.csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "scenario,world,track,speed_kmh,site,seed,estimator,rmse_m,max_error_m,p95_error_m,\
         sensing_j,system_j,sensing_saving,uwb_samples,radar_frames,collisions,completed"
    );
    // 2 scenarios × 3 seeds × 3 estimators.
    assert_eq!(lines.len(), 1 + 18);
    let cols = |i: usize| -> Vec<&str> { lines[i].split(',').collect() };
    // e1 sorts before e2 although it was listed second; seeds of e1 indices 0 and 1 from an
    // independent implementation of the documented hash (see job_seed's unit test).
    assert_eq!(
        cols(1)[..7],
        [
            "e1-straight-high",
            "office",
            "straight",
            "4",
            "0",
            "1792382956917382",
            "feel"
        ]
    );
    assert_eq!(cols(2)[5..7], ["1792382956917382", "imu_uwb"]);
    assert_eq!(cols(3)[5..7], ["1792382956917382", "imu_radar"]);
    assert_eq!(cols(4)[5..7], ["5743271600441441", "feel"]);
    assert_eq!(cols(10)[0], "e2-race-low");
    assert_eq!(cols(10)[5], job_seed("e2-race-low", 0).to_string());
    // One job file per job, one summary line per job.
    assert_eq!(fs::read_dir(dir.join("jobs")).unwrap().count(), 6);
    assert_eq!(read(&dir, "runs.jsonl").lines().count(), 6);
    // summary: header + 2 scenarios × 3 estimators.
    assert_eq!(read(&dir, "summary.csv").lines().count(), 7);
}

#[test]
fn outputs_do_not_depend_on_the_thread_count() {
    let one = scratch("threads-1");
    let two = scratch("threads-2");
    let jobs = jobs(8);
    batch(&jobs, &opts(&one, 1, None, false)).unwrap();
    batch(&jobs, &opts(&two, 2, None, false)).unwrap();
    assert_same_outputs(&one, &two);
    // Only the wall-clock fields of runs.jsonl may differ — and with the fake clock they do,
    // so the comparison above is not vacuous.
    assert_ne!(read(&one, "runs.jsonl"), read(&two, "runs.jsonl"));
}

/// Runs `jobs` as `count` shards under `root`; returns the shard directories and sizes.
fn run_shards(jobs: &[Job], count: u32, root: &Path) -> (Vec<PathBuf>, Vec<u64>) {
    (0..count)
        .map(|i| {
            let dir = root.join(format!("shard-{i}"));
            let shard = Some(Shard::new(i, count).unwrap());
            let size = batch(jobs, &opts(&dir, 1, shard, false)).unwrap();
            (dir, size)
        })
        .unzip()
}

#[test]
fn two_shards_merged_equal_unsharded() {
    let whole = scratch("two-shards-whole");
    let jobs = jobs(5);
    batch(&jobs, &opts(&whole, 1, None, false)).unwrap();
    let root = scratch("two-shards");
    let (dirs, sizes) = run_shards(&jobs, 2, &root);
    assert_eq!(sizes, [5, 5]);
    // Sharded runs differ from the whole (each holds half the rows) ...
    assert_ne!(read(&dirs[0], "runs.csv"), read(&whole, "runs.csv"));
    // ... and merged, in any order, equal it byte for byte.
    let merged = root.join("merged");
    assert!(
        merge(&[dirs[1].clone(), dirs[0].clone()], &merged)
            .unwrap()
            .report
            .is_complete()
    );
    assert_same_outputs(&whole, &merged);
}

#[test]
fn sites_share_the_run_seeds_and_shard_and_merge_like_seeds() {
    let jobs = plan_jobs(&[("scenarios/e1.ron".into(), "e1".into())], 2, Some(3)).unwrap();
    // 3 sites × 2 seeds; every site runs the same two seeds, so sites differ in the site alone.
    assert_eq!(jobs.len(), 6);
    for site in 0..3 {
        let seeds: Vec<u64> = jobs
            .iter()
            .filter(|j| j.site == Some(site))
            .map(|j| j.seed)
            .collect();
        assert_eq!(seeds, [job_seed("e1", 0), job_seed("e1", 1)]);
    }
    let whole = scratch("sites-whole");
    assert_eq!(batch(&jobs, &opts(&whole, 2, None, false)).unwrap(), 6);
    let mut names: Vec<String> = fs::read_dir(whole.join("jobs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names[0], "e1__site0000__00000.json");
    assert_eq!(names[5], "e1__site0002__00001.json");
    // runs.csv names each row's site, sorted by site, then seed index.
    let csv = read(&whole, "runs.csv");
    let sites: Vec<&str> = csv
        .lines()
        .skip(1)
        .step_by(3)
        .map(|l| l.split(',').nth(4).unwrap())
        .collect();
    assert_eq!(sites, ["0", "0", "1", "1", "2", "2"]);
    let root = scratch("sites-shards");
    let (dirs, sizes) = run_shards(&jobs, 4, &root);
    assert_eq!(sizes, [2, 2, 1, 1]);
    let merged = root.join("merged");
    assert!(merge(&dirs, &merged).unwrap().report.is_complete());
    assert_same_outputs(&whole, &merged);
    assert!(matches!(
        plan_jobs(&[("e1.ron".into(), "e1".into())], 2, Some(0)),
        Err(BatchError::NoSites)
    ));
}

#[test]
fn uneven_shards_merged_equal_unsharded() {
    let whole = scratch("shard-whole");
    let jobs = jobs(7); // 14 jobs over 3 shards: 5 + 5 + 4
    batch(&jobs, &opts(&whole, 2, None, false)).unwrap();
    let root = scratch("shards");
    let (dirs, sizes) = run_shards(&jobs, 3, &root);
    assert_eq!(sizes, [5, 5, 4]);
    // More shards than jobs: a shard with nothing to do succeeds with empty outputs.
    let idle = root.join("idle");
    let shard = Some(Shard::new(20, 21).unwrap());
    assert_eq!(batch(&jobs, &opts(&idle, 1, shard, false)).unwrap(), 0);
    assert_eq!(read(&idle, "runs.csv").lines().count(), 1);
    let merged = root.join("merged");
    let inputs: Vec<PathBuf> = dirs.iter().cloned().chain([idle]).collect();
    let report = merge(&inputs, &merged).unwrap().report;
    assert!(report.is_complete());
    assert_eq!((report.planned, report.skipped, report.rows), (14, 14, 42));
    assert_same_outputs(&whole, &merged);
    // The merged directory's job files are the shards' own.
    for entry in fs::read_dir(merged.join("jobs")).unwrap() {
        let name = entry.unwrap().file_name();
        let original = dirs
            .iter()
            .find_map(|d| fs::read(d.join("jobs").join(&name)).ok());
        assert_eq!(
            Some(fs::read(merged.join("jobs").join(&name)).unwrap()),
            original
        );
    }
}

#[test]
fn merge_reports_the_jobs_of_a_missing_shard() {
    let root = scratch("merge-missing");
    let jobs = jobs(3); // 6 jobs: shard 0 of 2 has sorted jobs 0, 2, 4
    let dir0 = root.join("s0");
    batch(
        &jobs,
        &opts(&dir0, 1, Some(Shard::new(0, 2).unwrap()), false),
    )
    .unwrap();
    let report = merge(&[dir0], &root.join("merged")).unwrap().report;
    assert!(!report.is_complete());
    let missing: Vec<(String, u32)> = report
        .missing
        .iter()
        .map(|id| (id.scenario.clone(), id.seed_index))
        .collect();
    assert_eq!(
        missing,
        [
            ("e1-straight-high".to_string(), 1),
            ("e2-race-low".to_string(), 0),
            ("e2-race-low".to_string(), 2),
        ]
    );
    assert_eq!(report.rows, 9);
}

#[test]
fn resume_runs_only_unfinished_jobs_and_matches_an_uninterrupted_batch() {
    let whole = scratch("resume-whole");
    let jobs = jobs(5);
    batch(&jobs, &opts(&whole, 2, None, false)).unwrap();

    // An interrupted batch: jobs with seed index ≥ 3 never finished, and one was killed while
    // its file was being written (a partial temporary file beside the finished ones).
    let dir = scratch("resume");
    let clock = AtomicU64::new(0);
    let report = run_batch(&jobs, &opts(&dir, 2, None, false), &NoProgress, |job| {
        if job.seed_index >= 3 {
            Err("interrupted".into())
        } else {
            Ok(fake_run(job, &clock))
        }
    })
    .unwrap();
    assert_eq!(
        (report.ran, report.failed.len(), report.missing.len()),
        (6, 4, 4)
    );
    let partial = dir
        .join("jobs")
        // Above Linux's largest process id (2²²): a process that no longer runs.
        .join(".e1-straight-high__00003.json.tmp4999999");
    fs::write(&partial, "{\"version\": 1, \"job\": {\"scen").unwrap();
    let done_before = fs::read(dir.join("jobs").join("e2-race-low__00001.json")).unwrap();

    let calls = AtomicU64::new(0);
    let resumed: Vec<(String, u32)> = {
        let seen = std::sync::Mutex::new(Vec::new());
        let progress = Counting::default();
        let report = run_batch(&jobs, &opts(&dir, 2, None, true), &progress, |job| {
            calls.fetch_add(1, Ordering::Relaxed);
            seen.lock()
                .unwrap()
                .push((job.scenario_name.clone(), job.seed_index));
            Ok(fake_run(job, &clock))
        })
        .unwrap();
        assert!(report.is_complete());
        assert_eq!((report.skipped, report.ran), (6, 4));
        assert_eq!(progress.counts(), (Some((10, 6)), 4, 0, 1));
        let mut seen = seen.into_inner().unwrap();
        seen.sort();
        seen
    };
    assert_eq!(calls.load(Ordering::Relaxed), 4);
    assert!(resumed.iter().all(|(_, i)| *i >= 3), "{resumed:?}");
    // Told stale by its process id, where /proc shows which run.
    if cfg!(target_os = "linux") {
        assert!(!partial.exists(), "stale temporary file left behind");
    }
    // A finished job is not rewritten.
    assert_eq!(
        fs::read(dir.join("jobs").join("e2-race-low__00001.json")).unwrap(),
        done_before
    );
    assert_same_outputs(&whole, &dir);

    // Resuming a complete batch runs nothing and rebuilds the same outputs.
    assert_eq!(batch(&jobs, &opts(&dir, 1, None, true)).unwrap(), 0);
    assert_same_outputs(&whole, &dir);
}

#[test]
fn resume_rejects_a_corrupt_job_file_and_names_it() {
    let dir = scratch("resume-corrupt");
    let jobs = jobs(2);
    batch(&jobs, &opts(&dir, 1, None, false)).unwrap();
    let file = dir.join("jobs").join("e2-race-low__00001.json");
    fs::write(&file, "{ not json").unwrap();
    let err = batch(&jobs, &opts(&dir, 1, None, true)).unwrap_err();
    assert!(matches!(err, BatchError::Corrupt { .. }), "{err:?}");
    assert!(
        err.to_string().contains(&file.display().to_string()),
        "{err}"
    );

    // A valid file of another job under this job's name is just as corrupt.
    let other = fs::read(dir.join("jobs").join("e2-race-low__00000.json")).unwrap();
    fs::write(&file, other).unwrap();
    let err = batch(&jobs, &opts(&dir, 1, None, true))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("e2-race-low__00001.json") && err.contains("seed index 0"),
        "{err}"
    );
}

#[test]
fn resume_needs_the_same_jobs_and_a_new_batch_needs_an_unused_directory() {
    let dir = scratch("resume-plan");
    batch(&jobs(2), &opts(&dir, 1, None, false)).unwrap();
    let err = batch(&jobs(3), &opts(&dir, 1, None, true)).unwrap_err();
    assert!(
        matches!(
            err,
            BatchError::PlanChanged {
                theirs: 4,
                ours: 6,
                ..
            }
        ),
        "{err:?}"
    );
    let err = batch(
        &jobs(2),
        &opts(&dir, 1, Some(Shard::new(0, 2).unwrap()), true),
    )
    .unwrap_err();
    assert!(err.to_string().contains("shard 0/2"), "{err}");
    let err = batch(&jobs(2), &opts(&dir, 1, None, false)).unwrap_err();
    assert!(
        matches!(err, BatchError::OutDirInUse { files: 4, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("--resume"), "{err}");
}

#[test]
fn confidence_interval_of_a_small_sample_by_hand() {
    // RMSE of the 8 seeds: 2, 4, 4, 4, 5, 5, 7, 9 cm; sensing energy 10, 12, …, 24 J.
    // By hand: RMSE mean 5 cm, s = √(32/7) = 2.13809 cm; t(0.975, 7) = 2.365 (printed table),
    // half-width 2.365 · 2.13809 / √8 = 1.7878 cm ⇒ [3.2122, 6.7878] cm. Energy: mean 17 J,
    // s = √(168/7) = 4.89898 J, half-width 2.365 · 4.89898 / √8 = 4.0963 J.
    let rmse_cm = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
    let dir = scratch("ci");
    let jobs = plan_jobs(&[("s.ron".into(), "s".into())], 8, None).unwrap();
    let clock = AtomicU64::new(0);
    run_batch(&jobs, &opts(&dir, 2, None, false), &NoProgress, |job| {
        let mut s = fake_run(job, &clock);
        let i = job.seed_index as usize;
        s.estimators.truncate(1);
        s.estimators[0].rmse_m = rmse_cm[i] / 100.0;
        s.energy.sensing_j = 10.0 + 2.0 * i as f64;
        Ok(s)
    })
    .unwrap();
    let summary = read(&dir, "summary.csv");
    let lines: Vec<&str> = summary.lines().collect();
    assert_eq!(lines.len(), 2);
    let v: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(v[..3], ["s", "feel", "8"]);
    let num = |k: usize| v[k].parse::<f64>().unwrap();
    let close =
        |got: f64, want: f64, tol: f64| assert!((got - want).abs() < tol, "{got} vs {want}");
    close(num(3), 0.05, 1e-12);
    close(num(4), 0.021_380_9, 1e-7);
    close(num(5), 0.032_122, 5e-6);
    close(num(6), 0.067_878, 5e-6);
    close(num(7), 17.0, 1e-12);
    close(num(8), 4.898_98, 1e-5);
    // The table's 3 decimals of t leave ±5e-4 · 1.732 J on the energy half-width.
    close(num(9), 17.0 - 4.0963, 1e-3);
    close(num(10), 17.0 + 4.0963, 1e-3);
    let md = read(&dir, "summary.md");
    assert!(
        md.contains("| s | feel | 8 | 5.00 | 2.14 | 3.21 – 6.79 | 17.00 | 4.90 | 12.90 – 21.10 |"),
        "{md}"
    );
}

#[test]
fn a_single_seed_has_no_interval() {
    let dir = scratch("one-seed");
    batch(&jobs(1), &opts(&dir, 1, None, false)).unwrap();
    let summary = read(&dir, "summary.csv");
    let row: Vec<&str> = summary.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(row[2], "1");
    assert_eq!([row[4], row[5], row[6], row[8], row[9], row[10]], [""; 6]);
    assert!(read(&dir, "summary.md").contains("| 1 |"));
}

#[test]
fn a_failing_job_is_reported_and_the_others_are_kept() {
    let dir = scratch("failing");
    let jobs = jobs(2);
    let clock = AtomicU64::new(0);
    let progress = Counting::default();
    let report = run_batch(&jobs, &opts(&dir, 2, None, false), &progress, |job| {
        match (job.scenario_name.as_str(), job.seed_index) {
            ("e2-race-low", 0) => Err("vehicle left the world".into()),
            // A summary of another seed: a wiring error the batch must not write as this job.
            ("e2-race-low", 1) => Ok(RunSummary {
                seed: 1,
                ..fake_run(job, &clock)
            }),
            _ => Ok(fake_run(job, &clock)),
        }
    })
    .unwrap();
    assert_eq!(report.failed.len(), 2);
    assert_eq!(progress.counts(), (Some((4, 0)), 2, 2, 1));
    assert_eq!(report.failed[0].error, "vehicle left the world");
    assert!(
        report.failed[1].error.contains("seed 1"),
        "{}",
        report.failed[1].error
    );
    assert_eq!(report.rows, 2 * 3);
    assert_eq!(fs::read_dir(dir.join("jobs")).unwrap().count(), 2);
}

#[test]
fn bad_arguments_are_errors_that_name_the_value() {
    let s = |name: &str| (PathBuf::from(format!("{name}.ron")), name.to_string());
    assert!(matches!(
        plan_jobs(&[], 3, None),
        Err(BatchError::NoScenarios)
    ));
    let err = plan_jobs(&[s("a")], 0, None).unwrap_err();
    assert!(matches!(err, BatchError::NoSeeds) && err.to_string().contains("--seeds 0"));
    // 4·10⁹ seeds at 2 sites would be 8·10⁹ jobs, 800 GB of job list: refused, not aborted.
    let err = plan_jobs(&[s("a")], 4_000_000_000, Some(2)).unwrap_err();
    assert!(
        matches!(
            err,
            BatchError::TooManyJobs {
                runs: 8_000_000_000,
                ..
            }
        ) && err.to_string().contains("scenarios × sites × seeds"),
        "{err}"
    );
    assert!(plan_jobs(&[s("a")], 500_000, Some(2)).is_ok());
    let err = plan_jobs(&[s("a"), ("other/a.ron".into(), "a".into())], 1, None).unwrap_err();
    assert!(
        err.to_string().contains("a.ron") && err.to_string().contains("other/a.ron"),
        "{err}"
    );

    let dir = scratch("bad-args");
    let err = batch(&[], &opts(&dir, 1, None, false)).unwrap_err();
    assert!(matches!(err, BatchError::NoJobs));
    // A shard built by hand, bypassing the parser, is checked too.
    let err = batch(
        &jobs(1),
        &opts(&dir, 1, Some(Shard { index: 3, count: 2 }), false),
    )
    .unwrap_err();
    assert!(err.to_string().contains("\"3/2\""), "{err}");
    let twice: Vec<Job> = jobs(1).into_iter().chain(jobs(1)).collect();
    assert!(matches!(
        batch(&twice, &opts(&dir, 1, None, false)),
        Err(BatchError::DuplicateJob { seed_index: 0, .. })
    ));

    // An output directory that cannot be created: its parent is a file.
    let file = dir.join("a-file");
    fs::write(&file, "").unwrap();
    let out = file.join("out");
    let err = batch(&jobs(1), &opts(&out, 1, None, false)).unwrap_err();
    assert!(
        matches!(err, BatchError::OutDir { .. }) && err.is_bad_input(),
        "{err:?}"
    );
    assert!(
        err.to_string().contains(&out.display().to_string()),
        "{err}"
    );
}

#[test]
fn merge_rejects_bad_inputs_and_names_them() {
    let root = scratch("merge-bad");
    assert!(matches!(
        merge(&[], &root.join("m")),
        Err(BatchError::NoInputs)
    ));
    let plain = root.join("plain");
    fs::create_dir_all(&plain).unwrap();
    let err = merge(std::slice::from_ref(&plain), &root.join("m")).unwrap_err();
    assert!(
        err.to_string().contains(&plain.display().to_string()),
        "{err}"
    );

    let a = root.join("a");
    batch(&jobs(2), &opts(&a, 1, None, false)).unwrap();
    let file = a.join("jobs").join("e1-straight-high__00001.json");
    fs::write(&file, "[]").unwrap();
    let err = merge(std::slice::from_ref(&a), &root.join("m")).unwrap_err();
    assert!(
        err.to_string().contains(&file.display().to_string()),
        "{err}"
    );

    // The same job with other results in two inputs.
    let b = root.join("b");
    let c = root.join("c");
    batch(&jobs(1), &opts(&b, 1, None, false)).unwrap();
    let clock = AtomicU64::new(0);
    run_batch(&jobs(1), &opts(&c, 1, None, false), &NoProgress, |job| {
        let mut s = fake_run(job, &clock);
        s.collisions += 1;
        Ok(s)
    })
    .unwrap();
    let err = merge(&[b.clone(), c], &root.join("m2")).unwrap_err();
    assert!(matches!(err, BatchError::ConflictingJob { .. }), "{err:?}");
    // The same job run twice (other wall-clock times, same results) merges.
    let rerun = root.join("rerun");
    let clock = AtomicU64::new(100);
    run_batch(
        &jobs(1),
        &opts(&rerun, 1, None, false),
        &NoProgress,
        |job| Ok(fake_run(job, &clock)),
    )
    .unwrap();
    assert_ne!(read(&b, "runs.jsonl"), read(&rerun, "runs.jsonl"));
    assert!(
        merge(&[b.clone(), rerun], &root.join("m3"))
            .unwrap()
            .report
            .is_complete()
    );
    // Merging into a directory that holds jobs is refused, without offering --resume (which
    // a merge does not have).
    let err = merge(std::slice::from_ref(&b), &b).unwrap_err();
    assert!(
        matches!(err, BatchError::OutDirInUse { merging: true, .. })
            && err
                .to_string()
                .contains("merge into a new output directory")
            && !err.to_string().contains("--resume"),
        "{err}"
    );
}

/// A scenario changed since its results were made is refused on `--resume` and in a merge,
/// naming it: before, a resumed batch mixed runs at 4 km/h and at 2 km/h under one name, and
/// its summary averaged them as one scenario.
#[test]
fn results_of_a_changed_scenario_are_not_mixed_with_new_ones() {
    let dir = scratch("changed-scenario");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let shipped = fs::read_to_string(root.join("scenarios/e1-straight-high.ron")).unwrap();
    let world = root.join("worlds/office.ron").canonicalize().unwrap();
    let scenario = shipped.replace(
        "\"../worlds/office.ron\"",
        &format!("{:?}", world.display().to_string()),
    );
    assert_ne!(scenario, shipped);
    let path = dir.join("s.ron");
    fs::write(&path, &scenario).unwrap();
    let jobs = plan_jobs(&[(path.clone(), "s".into())], 2, None).unwrap();
    let shard = |i| {
        opts(
            &dir.join(format!("shard{i}")),
            1,
            Some(Shard::new(i, 2).unwrap()),
            false,
        )
    };
    batch(&jobs, &shard(0)).unwrap();
    fs::write(&path, scenario.replace("speed_kmh: 4.0", "speed_kmh: 2.0")).unwrap();
    let err = batch(
        &jobs,
        &BatchOptions {
            resume: true,
            ..shard(0)
        },
    )
    .unwrap_err();
    assert!(
        matches!(&err, BatchError::ScenarioChanged { name, .. } if name == "s"),
        "{err:?}"
    );
    batch(&jobs, &shard(1)).unwrap();
    let err = merge(
        &[dir.join("shard0"), dir.join("shard1")],
        &dir.join("merged"),
    )
    .unwrap_err();
    assert!(err.to_string().contains("\"s\" has changed"), "{err}");
}
