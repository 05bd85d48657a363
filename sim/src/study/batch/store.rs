//! The batch directory on disk: one file per finished job in `DIR/jobs/`, the plan in
//! `DIR/batch.json`, every file written atomically (temporary file, flush to disk, rename),
//! so a process killed at any instant leaves either the complete file or none.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{BatchError, JobId, Shard, Study};
use crate::io::output::AtomicFile;
use crate::run::summary::RunSummary;

/// Version of the job and plan file formats; a file of another version is rejected.
pub(super) const FORMAT_VERSION: u32 = 1;

/// Sub-directory of the output directory that holds the job files.
pub(super) const JOBS_DIR: &str = "jobs";

/// File name of the plan in the output directory.
pub(super) const PLAN_FILE: &str = "batch.json";

/// `DIR/jobs/<scenario>__<index>.json`: one finished job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct JobRecord {
    /// Format version, [`FORMAT_VERSION`].
    pub version: u32,
    /// Which job this is.
    pub job: JobId,
    /// What the run measured.
    pub summary: RunSummary,
}

impl JobRecord {
    /// The record with its wall-clock fields (`wall_time_s`, `realtime_factor`, every
    /// estimator's `step_ns`) cleared: equal for two runs of the same job.
    pub fn without_wall_time(&self) -> Self {
        let mut r = self.clone();
        r.summary.wall_time_s = 0.0;
        r.summary.realtime_factor = 0.0;
        for e in &mut r.summary.estimators {
            e.step_ns = 0.0;
        }
        r
    }
}

/// `DIR/batch.json`: the whole batch's jobs (all shards), so a merge can tell which are missing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PlanFile {
    /// Format version, [`FORMAT_VERSION`].
    pub version: u32,
    /// The shard this directory holds; `None` for a whole batch or a merge.
    pub shard: Option<Shard>,
    /// The sweep or characterization the jobs belong to; absent for a batch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study: Option<Study>,
    /// Every job of the batch, sorted by scenario name, site and seed index.
    pub jobs: Vec<JobId>,
    /// Each scenario's fingerprint by name (see [`super::scenario_fingerprint`]), so that
    /// `--resume` and `feel merge` refuse results of a scenario changed since; absent from
    /// plans written before it was kept.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub scenarios: std::collections::BTreeMap<String, String>,
}

/// File name of a job's file: for a study's job `p<setting>__`, then the scenario name with
/// every byte outside `[A-Za-z0-9._-]` percent-encoded (so any name gives a plain, distinct
/// file name), `__site<S>` for a job at site seed S (`feel batch --sites`), `__`, the seed
/// index.
pub(super) fn job_file_name(id: &JobId) -> String {
    let mut name = String::with_capacity(id.scenario.len() + 24);
    if let Some(p) = id.setting {
        let _ = write!(name, "p{p:04}__");
    }
    for b in id.scenario.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-') {
            name.push(char::from(b));
        } else {
            let _ = write!(name, "%{b:02X}");
        }
    }
    if let Some(site) = id.site {
        let _ = write!(name, "__site{site:04}");
    }
    let _ = write!(name, "__{:05}.json", id.seed_index);
    name
}

/// Creates `dir` and `dir/jobs`.
pub(super) fn create_dirs(dir: &Path) -> Result<PathBuf, BatchError> {
    let jobs = dir.join(JOBS_DIR);
    fs::create_dir_all(&jobs).map_err(|source| BatchError::OutDir {
        path: dir.to_path_buf(),
        source,
    })?;
    Ok(jobs)
}

/// Writes `bytes` to `path` atomically, as every output is ([`AtomicFile::write_all`]): a
/// temporary file beside it, synced to the disk, then renamed over `path`.
pub(super) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), BatchError> {
    AtomicFile::write_all(path, bytes).map_err(|e| BatchError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.message),
    })
}

/// The complete job files (`*.json`, not temporaries) in `jobs_dir`, sorted by file name.
pub(super) fn job_files(jobs_dir: &Path) -> Result<Vec<PathBuf>, BatchError> {
    let mut files: Vec<PathBuf> = read_dir(jobs_dir)?
        .into_iter()
        .filter(|e| {
            let name = e.file_name();
            let name = name.to_string_lossy();
            !name.starts_with('.') && name.ends_with(".json")
        })
        .map(|e| e.path())
        .collect();
    files.sort();
    Ok(files)
}

fn read_dir(dir: &Path) -> Result<Vec<fs::DirEntry>, BatchError> {
    let io = |source| BatchError::Read {
        path: dir.to_path_buf(),
        source,
    };
    fs::read_dir(dir)
        .map_err(io)?
        .collect::<Result<Vec<_>, _>>()
        .map_err(io)
}

/// Serializes `value` as pretty JSON with a final newline.
pub(super) fn to_json<T: Serialize>(value: &T, path: &Path) -> Result<Vec<u8>, BatchError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| BatchError::Encode {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// Reads a job file; any defect (unreadable, not JSON, wrong version, a different job than
/// `expected`) is an error naming the file.
pub(super) fn read_job(path: &Path, expected: Option<&JobId>) -> Result<JobRecord, BatchError> {
    let record: JobRecord = read_json(path)?;
    let corrupt = |reason: String| BatchError::Corrupt {
        path: path.to_path_buf(),
        reason,
    };
    if record.version != FORMAT_VERSION {
        return Err(corrupt(format!(
            "format version {} (this build reads {FORMAT_VERSION})",
            record.version
        )));
    }
    if let Some(id) = expected
        && record.job != *id
    {
        return Err(corrupt(format!(
            "holds {} but the file name belongs to {id}",
            record.job
        )));
    }
    if record.summary.scenario != record.job.scenario || record.summary.seed != record.job.seed {
        return Err(corrupt(format!(
            "its summary is of scenario {:?} seed {}, not of {}",
            record.summary.scenario, record.summary.seed, record.job
        )));
    }
    Ok(record)
}

/// Reads the plan of the batch directory `dir`.
pub(super) fn read_plan(dir: &Path) -> Result<PlanFile, BatchError> {
    let path = dir.join(PLAN_FILE);
    if !path.is_file() {
        return Err(BatchError::NotABatchDir {
            path: dir.to_path_buf(),
        });
    }
    let plan: PlanFile = read_json(&path)?;
    if plan.version != FORMAT_VERSION {
        return Err(BatchError::Corrupt {
            path,
            reason: format!(
                "format version {} (this build reads {FORMAT_VERSION})",
                plan.version
            ),
        });
    }
    Ok(plan)
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, BatchError> {
    let bytes = fs::read(path).map_err(|source| BatchError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_slice(&bytes).map_err(|e| BatchError::Corrupt {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(scenario: &str, seed_index: u32) -> JobId {
        JobId {
            setting: None,
            scenario: scenario.into(),
            site: None,
            seed_index,
            seed: 0,
        }
    }

    #[test]
    fn file_names_are_plain_and_distinct() {
        assert_eq!(
            job_file_name(&id("e1-straight-high", 7)),
            "e1-straight-high__00007.json"
        );
        assert_eq!(job_file_name(&id("a/b c", 0)), "a%2Fb%20c__00000.json");
        // '%' itself is encoded, so an encoded name cannot collide with a literal one.
        assert_ne!(job_file_name(&id("a%2Fb", 0)), job_file_name(&id("a/b", 0)));
    }
}
