//! The aggregate files of a batch directory, rebuilt from the job records: `runs.csv`,
//! `runs.jsonl`, `summary.csv`, `summary.md`. Every file is a pure function of the sorted
//! records, so it is byte-identical whatever the thread count, sharding or resumption.

use std::fmt::Write as _;
use std::path::Path;

use super::BatchError;
use super::stats::Stats;
use super::store::{JobRecord, write_atomic};

/// Header of `runs.csv` (DESIGN.md / issue 6): one row per scenario × seed × estimator.
const RUNS_HEADER: [&str; 17] = [
    "scenario",
    "world",
    "track",
    "speed_kmh",
    "site",
    "seed",
    "estimator",
    "rmse_m",
    "max_error_m",
    "p95_error_m",
    "sensing_j",
    "system_j",
    "sensing_saving",
    "uwb_samples",
    "radar_frames",
    "collisions",
    "completed",
];

/// Header of `summary.csv`: one row per scenario × estimator.
const SUMMARY_HEADER: [&str; 11] = [
    "scenario",
    "estimator",
    "n",
    "rmse_mean_m",
    "rmse_std_m",
    "rmse_ci95_low_m",
    "rmse_ci95_high_m",
    "sensing_mean_j",
    "sensing_std_j",
    "sensing_ci95_low_j",
    "sensing_ci95_high_j",
];

/// One scenario × estimator group of `summary.*`.
struct Group<'a> {
    scenario: &'a str,
    estimator: &'a str,
    rmse: Stats,
    sensing: Stats,
}

/// Writes the four aggregate files into `dir` from `records`, which must be sorted by
/// scenario name and seed index. Returns the number of `runs.csv` rows.
pub(super) fn write_aggregates(dir: &Path, records: &[JobRecord]) -> Result<usize, BatchError> {
    let path = dir.join("runs.csv");
    let (text, rows) = runs_csv(&path, records)?;
    write_atomic(&path, text.as_bytes())?;
    let path = dir.join("runs.jsonl");
    write_atomic(&path, &runs_jsonl(&path, records)?)?;
    let groups = groups(records);
    let path = dir.join("summary.csv");
    write_atomic(&path, summary_csv(&path, &groups)?.as_bytes())?;
    write_atomic(
        &dir.join("summary.md"),
        summary_md(&groups, records.len()).as_bytes(),
    )?;
    Ok(rows)
}

/// CSV text from a header and rows (the csv crate: quotes a field only when it must).
fn csv_text<R, S>(path: &Path, header: &[&str], rows: R) -> Result<String, BatchError>
where
    R: IntoIterator<Item = Vec<S>>,
    S: AsRef<[u8]>,
{
    let err = |reason: String| BatchError::Encode {
        path: path.to_path_buf(),
        reason,
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(|e| err(e.to_string()))?;
    for row in rows {
        w.write_record(row).map_err(|e| err(e.to_string()))?;
    }
    let bytes = w.into_inner().map_err(|e| err(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| err(e.to_string()))
}

fn runs_csv(path: &Path, records: &[JobRecord]) -> Result<(String, usize), BatchError> {
    let rows: Vec<Vec<String>> = records
        .iter()
        .flat_map(|r| {
            let s = &r.summary;
            // f64 Display is the shortest text that reads back to the same number.
            s.estimators.iter().map(move |e| {
                vec![
                    s.scenario.clone(),
                    s.world.clone(),
                    s.track.clone(),
                    s.speed_kmh.to_string(),
                    s.site.to_string(),
                    s.seed.to_string(),
                    e.name.clone(),
                    e.rmse_m.to_string(),
                    e.max_error_m.to_string(),
                    e.p95_error_m.to_string(),
                    s.energy.sensing_j.to_string(),
                    s.energy.system_j.to_string(),
                    s.energy.sensing_saving.to_string(),
                    s.samples.uwb.to_string(),
                    s.samples.radar.to_string(),
                    s.collisions.to_string(),
                    s.track_completed.to_string(),
                ]
            })
        })
        .collect();
    let n = rows.len();
    Ok((csv_text(path, &RUNS_HEADER, rows)?, n))
}

/// One run summary per line, in record order; wall-clock fields (`wall_time_s`,
/// `realtime_factor`, `step_ns`) are kept here (and only here), so this is the one aggregate
/// that differs between two identical batches.
fn runs_jsonl(path: &Path, records: &[JobRecord]) -> Result<Vec<u8>, BatchError> {
    let mut out = Vec::new();
    for r in records {
        serde_json::to_writer(&mut out, &r.summary).map_err(|e| BatchError::Encode {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        out.push(b'\n');
    }
    Ok(out)
}

/// Groups by scenario (record order) and estimator (the order of the scenario's first run).
fn groups(records: &[JobRecord]) -> Vec<Group<'_>> {
    let mut groups = Vec::new();
    let mut start = 0;
    while start < records.len() {
        let scenario = records[start].job.scenario.as_str();
        let end = start
            + records[start..]
                .iter()
                .take_while(|r| r.job.scenario == scenario)
                .count();
        let runs = &records[start..end];
        for e in &runs[0].summary.estimators {
            let mut rmse = Vec::with_capacity(runs.len());
            let mut sensing = Vec::with_capacity(runs.len());
            for r in runs {
                if let Some(x) = r.summary.estimators.iter().find(|x| x.name == e.name) {
                    rmse.push(x.rmse_m);
                    sensing.push(r.summary.energy.sensing_j);
                }
            }
            if let (Some(rmse), Some(sensing)) = (Stats::of(&rmse), Stats::of(&sensing)) {
                groups.push(Group {
                    scenario,
                    estimator: &e.name,
                    rmse,
                    sensing,
                });
            }
        }
        start = end;
    }
    groups
}

/// A value for CSV: the number, or an empty field when undefined (n = 1).
fn opt(x: Option<f64>) -> String {
    x.map_or_else(String::new, |x| x.to_string())
}

fn summary_csv(path: &Path, groups: &[Group<'_>]) -> Result<String, BatchError> {
    let rows = groups.iter().map(|g| {
        let (rl, rh) = g.rmse.ci95_of_non_negative().unzip();
        let (sl, sh) = g.sensing.ci95_of_non_negative().unzip();
        vec![
            g.scenario.to_string(),
            g.estimator.to_string(),
            g.rmse.n.to_string(),
            g.rmse.mean.to_string(),
            opt(g.rmse.std),
            opt(rl),
            opt(rh),
            g.sensing.mean.to_string(),
            opt(g.sensing.std),
            opt(sl),
            opt(sh),
        ]
    });
    csv_text(path, &SUMMARY_HEADER, rows)
}

fn summary_md(groups: &[Group<'_>], runs: usize) -> String {
    let mut md = String::from("# Batch summary\n\n");
    let _ = writeln!(
        md,
        "{runs} runs. Per scenario and estimator: mean, sample standard deviation and the 95 % \
         confidence interval of the mean (Student t, n − 1 degrees of freedom) of the position \
         RMSE and of the sensing energy (IMU + UWB + radar; the same for every estimator of a \
         run). Neither can be negative: an interval reaching below 0 starts at 0. \"–\" where \
         n = 1.\n"
    );
    md.push_str(
        "| scenario | estimator | n | RMSE mean (cm) | RMSE std (cm) | RMSE 95 % CI (cm) \
         | sensing mean (J) | sensing std (J) | sensing 95 % CI (J) |\n",
    );
    md.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    let fixed = |x: Option<f64>, scale: f64, digits: usize| {
        x.map_or_else(|| "–".to_string(), |x| format!("{:.digits$}", x * scale))
    };
    let interval = |s: &Stats, scale: f64, digits: usize| {
        s.ci95_of_non_negative().map_or_else(
            || "–".to_string(),
            |(lo, hi)| format!("{:.digits$} – {:.digits$}", lo * scale, hi * scale),
        )
    };
    for g in groups {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            g.scenario.replace('|', "\\|"),
            g.estimator,
            g.rmse.n,
            fixed(Some(g.rmse.mean), 100.0, 2),
            fixed(g.rmse.std, 100.0, 2),
            interval(&g.rmse, 100.0, 2),
            fixed(Some(g.sensing.mean), 1.0, 2),
            fixed(g.sensing.std, 1.0, 2),
            interval(&g.sensing, 1.0, 2),
        );
    }
    md
}
