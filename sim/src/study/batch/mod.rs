//! Batches: every scenario × seed run on a thread pool, each finished job saved at once, the
//! aggregates (`runs.csv`, `runs.jsonl`, `summary.csv`, `summary.md`) rebuilt from the saved
//! jobs — so the outputs are byte-identical whatever the thread count, however the batch is
//! sharded over machines and merged, and however often it was killed and resumed.
//!
//! The output directory `DIR`:
//! - `DIR/batch.json` — the plan: every job of the batch (all shards), and this shard;
//! - `DIR/jobs/<scenario>__<index>.json` — one finished job (its id and run summary), written
//!   atomically (temporary file, flushed to disk, renamed) the moment the job finishes, so a
//!   process killed by SIGKILL loses no finished job and leaves no half-written one;
//! - the aggregates, rebuilt from the job files at the end of [`run_batch`] and [`merge`].
//!
//! Rows are sorted by scenario name (byte order), seed index, then the scenario's estimator
//! order. Wall-clock fields (`wall_time_s`, `realtime_factor`, the estimators' `step_ns`)
//! appear only in `runs.jsonl` and the job files, never in the CSV or Markdown files.
//! One batch process per output directory at a time.

mod output;
pub mod stats;
mod store;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::run::summary::RunSummary;
use store::{FORMAT_VERSION, JobRecord, PlanFile};

/// One run of a batch: a scenario with one of its seeds (and, for a sweep's job, a setting).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Job {
    /// For a sweep's or characterization's job, its setting: an index into
    /// [`Study::settings`]; `None` for a batch's job.
    pub setting: Option<u32>,
    /// The scenario file.
    pub scenario_path: PathBuf,
    /// The scenario's `name` (unique within a batch; it keys the job files).
    pub scenario_name: String,
    /// The as-built site seed the job runs at (`feel batch --sites N`: 0 ..= N − 1); `None`:
    /// the scenario's own.
    pub site: Option<u64>,
    /// Which of the scenario's seeds, 0 ..= `--seeds` − 1.
    pub seed_index: u32,
    /// The run's seed, [`job_seed`]`(scenario_name, seed_index)`.
    pub seed: u64,
}

impl Job {
    /// The job's identity as stored in its file and in the plan.
    pub fn id(&self) -> JobId {
        JobId {
            setting: self.setting,
            scenario: self.scenario_name.clone(),
            site: self.site,
            seed_index: self.seed_index,
            seed: self.seed,
        }
    }
}

/// A job's identity in the files: setting (a study's jobs only), scenario name, seed index,
/// seed. Orders as the outputs do.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobId {
    /// A sweep's or characterization's setting, an index into [`Study::settings`]; absent
    /// from a batch's files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setting: Option<u32>,
    /// Scenario name.
    pub scenario: String,
    /// The as-built site seed (`feel batch --sites`); absent: the scenario's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub site: Option<u64>,
    /// Seed index within the scenario.
    pub seed_index: u32,
    /// The run's seed.
    pub seed: u64,
}

impl fmt::Display for JobId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = self.setting {
            write!(f, "setting {p}, ")?;
        }
        write!(f, "scenario {:?} ", self.scenario)?;
        if let Some(site) = self.site {
            write!(f, "site {site} ")?;
        }
        write!(f, "seed index {} (seed {})", self.seed_index, self.seed)
    }
}

/// SplitMix64 increment, ⌊2⁶⁴ / φ⌋ (Steele, Lea & Flood, "Fast splittable pseudorandom number
/// generators", OOPSLA 2014).
const SPLITMIX_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The seed of job (`scenario_name`, `seed_index`): the top 53 bits of the
/// (`seed_index` + 1)-th output of a SplitMix64 generator whose state starts at the 64-bit
/// FNV-1a hash of the name's UTF-8 bytes. It depends on nothing else — not on job order,
/// threads or shards — and is reproducible in any language from this description. 53 bits
/// (< 2⁵³) so that the seed survives every tool that reads JSON numbers as doubles
/// (JavaScript, jq) and fits a signed 64-bit CSV column: `feel run --seed` of a value read
/// back from `runs.csv` or `runs.jsonl` repeats the run.
pub fn job_seed(scenario_name: &str, seed_index: u32) -> u64 {
    let hash = fnv1a(scenario_name.as_bytes());
    let state = hash.wrapping_add(SPLITMIX_GAMMA.wrapping_mul(u64::from(seed_index) + 1));
    splitmix64_mix(state) >> 11
}

/// FNV-1a, 64 bit: offset basis and prime of the FNV specification (Fowler, Noll, Vo).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xCBF2_9CE4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// A fingerprint of the scenario file `path` as loaded, with its world, map and parameter
/// files (FNV-1a of its full description, 16 hex digits): what a job's results depend on
/// besides its seed and the build. Loaded from its resolved path, so that the working
/// directory does not count; `"unreadable"` when it does not load (its jobs fail).
pub fn scenario_fingerprint(path: &Path) -> String {
    path.canonicalize()
        .ok()
        .and_then(|p| crate::scenario::load_scenario(&p).ok())
        .map_or_else(
            || "unreadable".to_owned(),
            |s| format!("{:016x}", fnv1a(format!("{s:?}").as_bytes())),
        )
}

/// SplitMix64's output function (the variant "Mix13" of Stafford's finalizers).
fn splitmix64_mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Most runs in one batch or sweep: the job list is held in memory (about 100 B a job), and
/// 10⁶ runs of the paper matrix are about 14 h on one core. A larger study is split into
/// batches (disjoint `--sites` or scenario lists) and merged.
pub const MAX_JOBS: u64 = 1_000_000;

/// The threads of a pool for `jobs` jobs when `threads` are asked for (0: one per core): no
/// more than there are jobs, whose extra threads only cost their start (`--threads 5000` took
/// 18 s for a 0.03 s run).
pub(crate) fn pool_threads(threads: usize, jobs: usize) -> usize {
    if threads == 0 {
        0
    } else {
        threads.min(jobs.max(1))
    }
}

/// [`BatchError::TooManyJobs`] unless `runs` ≤ [`MAX_JOBS`]; `what` says how they multiply.
pub fn check_job_count(runs: u64, what: &str) -> Result<(), BatchError> {
    if runs > MAX_JOBS {
        return Err(BatchError::TooManyJobs {
            runs,
            what: what.to_owned(),
        });
    }
    Ok(())
}

/// The first scenario both plans fingerprint, differently (plans written before the
/// fingerprints were kept have none to compare).
fn changed_scenario(
    theirs: &BTreeMap<String, String>,
    ours: &BTreeMap<String, String>,
) -> Option<String> {
    theirs
        .iter()
        .find(|(name, print)| ours.get(*name).is_some_and(|p| p != *print))
        .map(|(name, _)| name.clone())
}

/// The jobs of a batch: each scenario (path, name) × site × seed index 0 .. `seeds`, in that
/// order. `sites`: `None` runs each scenario at its own site; `Some(n)` at the site seeds
/// 0 .. n, every site with the same run seeds, so that sites are compared on the same noise.
pub fn plan_jobs(
    scenarios: &[(PathBuf, String)],
    seeds: u32,
    sites: Option<u32>,
) -> Result<Vec<Job>, BatchError> {
    if scenarios.is_empty() {
        return Err(BatchError::NoScenarios);
    }
    if seeds == 0 {
        return Err(BatchError::NoSeeds);
    }
    if sites == Some(0) {
        return Err(BatchError::NoSites);
    }
    check_job_count(
        scenarios.len() as u64 * u64::from(sites.unwrap_or(1)) * u64::from(seeds),
        "scenarios × sites × seeds",
    )?;
    let site_list: Vec<Option<u64>> = match sites {
        None => vec![None],
        Some(n) => (0..u64::from(n)).map(Some).collect(),
    };
    let jobs: Vec<Job> = scenarios
        .iter()
        .flat_map(|(path, name)| {
            site_list.iter().flat_map(move |&site| {
                (0..seeds).map(move |seed_index| Job {
                    setting: None,
                    scenario_path: path.clone(),
                    scenario_name: name.clone(),
                    site,
                    seed_index,
                    seed: job_seed(name, seed_index),
                })
            })
        })
        .collect();
    sorted_unique(&jobs)?;
    Ok(jobs)
}

/// One of `count` slices of a batch, numbered from 0: `--shard I/N`, 0 ≤ I < N. Zero-based
/// because Kubernetes' `JOB_COMPLETION_INDEX` is and a Slurm array `--array=0-(N-1)` gives
/// `SLURM_ARRAY_TASK_ID` the same range. Job k of the batch (sorted by scenario name and seed
/// index) belongs to shard k mod N, so shards differ in size by at most one job.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// This shard's number, 0 ..= `count` − 1.
    pub index: u32,
    /// Number of shards, ≥ 1.
    pub count: u32,
}

impl Shard {
    /// Shard `index` of `count`, checked.
    pub fn new(index: u32, count: u32) -> Result<Self, BatchError> {
        let bad = |reason: String| BatchError::BadShard {
            value: format!("{index}/{count}"),
            reason,
        };
        if count == 0 {
            return Err(bad("the shard count N must be at least 1".into()));
        }
        if index >= count {
            return Err(bad(format!(
                "the index {index} must be below the shard count {count}: shards are \
                 numbered from 0 to {} (Slurm --array=0-{}, Kubernetes JOB_COMPLETION_INDEX)",
                count - 1,
                count - 1
            )));
        }
        Ok(Self { index, count })
    }

    /// Whether job `k` (0-based) of the batch sorted by scenario name and seed index belongs
    /// to this shard: `k mod count == index`.
    pub fn holds(&self, k: usize) -> bool {
        k as u64 % u64::from(self.count) == u64::from(self.index)
    }
}

impl FromStr for Shard {
    type Err = BatchError;

    /// Parses `I/N`, for example `0/4`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |reason: &str| BatchError::BadShard {
            value: s.to_string(),
            reason: reason.to_string(),
        };
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected I/N, for example 0/4 (shard I of N, I from 0)"))?;
        let index = i
            .trim()
            .parse()
            .map_err(|_| bad("the index I is not a whole number ≥ 0"))?;
        let count = n
            .trim()
            .parse()
            .map_err(|_| bad("the shard count N is not a whole number ≥ 1"))?;
        Self::new(index, count).map_err(|e| match e {
            BatchError::BadShard { reason, .. } => bad(&reason),
            other => other,
        })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What a directory of job files belongs to when it is not a batch: a sweep or a
/// characterization, whose outputs [`merge`] leaves to the study (it only joins the jobs).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Which study.
    pub kind: StudyKind,
    /// The study file (`feel sweep FILE`), absolute, so the merge can read it again.
    pub file: PathBuf,
    /// Every setting of the study, as text, in its order: a job's [`JobId::setting`] indexes
    /// this list, and shards of one study hold the same list.
    pub settings: Vec<String>,
}

/// The kinds of [`Study`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StudyKind {
    /// `feel sweep FILE`.
    Sweep,
    /// `feel sweep --characterize FILE`.
    Characterize,
}

/// What a directory of the job store holds, as text for errors: a batch, or the study's kind
/// and file.
fn holds_text(study: Option<&Study>) -> String {
    match study {
        None => "a batch".into(),
        Some(s) => format!(
            "{} of {}",
            match s.kind {
                StudyKind::Sweep => "a sweep",
                StudyKind::Characterize => "a characterization",
            },
            s.file.display()
        ),
    }
}

/// How to run a batch.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BatchOptions {
    /// Worker threads; 0 = one per CPU core (rayon's default).
    pub threads: usize,
    /// The output directory (created if missing).
    pub out_dir: PathBuf,
    /// Run only this slice of the jobs; `None` = all.
    pub shard: Option<Shard>,
    /// Continue a batch in `out_dir`: skip the jobs whose files are there.
    pub resume: bool,
}

/// Receives a batch's progress; called from the worker threads.
pub trait Progress: Sync {
    /// Before the first job: `total` jobs in this run (this shard), `skipped` of them already
    /// done (resume).
    fn start(&self, total: u64, skipped: u64);
    /// A job finished and its file is written.
    fn job_done(&self, job: &Job, summary: &RunSummary);
    /// A job failed with `error`; the batch goes on without it.
    fn job_failed(&self, job: &Job, error: &str);
    /// After the last job, before the aggregates are written.
    fn finish(&self);
}

/// A [`Progress`] that reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&self, _total: u64, _skipped: u64) {}
    fn job_done(&self, _job: &Job, _summary: &RunSummary) {}
    fn job_failed(&self, _job: &Job, _error: &str) {}
    fn finish(&self) {}
}

/// A job that failed, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JobFailure {
    /// Which job.
    pub job: JobId,
    /// The run's error message.
    pub error: String,
}

/// What a batch or a merge produced.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BatchReport {
    /// The output directory.
    pub out_dir: PathBuf,
    /// Jobs this directory is responsible for: the shard's (or the batch's) jobs; for a
    /// merge, every job of the merged batches' plans.
    pub planned: usize,
    /// Jobs run now.
    pub ran: usize,
    /// Jobs already done: skipped on `--resume`; for a merge, the jobs merged.
    pub skipped: usize,
    /// Jobs that failed now, in output order.
    pub failed: Vec<JobFailure>,
    /// Planned jobs without a result in the outputs (failed ones; for a merge, those no
    /// input directory holds — a shard not run or not finished).
    pub missing: Vec<JobId>,
    /// Rows of `runs.csv`.
    pub rows: usize,
}

impl BatchReport {
    /// Whether every planned job has its result in the outputs.
    pub fn is_complete(&self) -> bool {
        self.missing.is_empty()
    }
}

/// Why a batch or a merge could not be done. Every variant names the value or path.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// No scenario files.
    #[error("no scenarios given: a batch needs at least one scenario file")]
    NoScenarios,
    /// `--seeds 0`.
    #[error("--seeds 0: a batch needs at least one seed per scenario")]
    NoSeeds,
    /// `--sites 0`.
    #[error(
        "--sites 0: give at least one site, or leave --sites out to run each scenario at its own"
    )]
    NoSites,
    /// An empty job list.
    #[error("no jobs to run: a batch needs at least one scenario and one seed")]
    NoJobs,
    /// More runs than [`MAX_JOBS`].
    #[error(
        "{runs} runs ({what}): at most {MAX_JOBS} in one batch; split the study into several \
         batches and merge them"
    )]
    TooManyJobs {
        /// How many runs were asked for.
        runs: u64,
        /// How they multiply.
        what: String,
    },
    /// A `--shard` value that is not `I/N` with 0 ≤ I < N.
    #[error("bad --shard {value:?}: {reason}")]
    BadShard {
        /// The value as given.
        value: String,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// Two scenario files with the same `name`.
    #[error(
        "scenario name {name:?} is used by both {} and {}: job files are named after the \
         scenario, so names must be unique within a batch",
        first.display(),
        second.display()
    )]
    DuplicateScenario {
        /// The shared name.
        name: String,
        /// One file.
        first: PathBuf,
        /// The other file.
        second: PathBuf,
    },
    /// The same scenario and seed index twice in a job list.
    #[error("job of scenario {scenario:?} seed index {seed_index} is listed twice")]
    DuplicateJob {
        /// Scenario name.
        scenario: String,
        /// Seed index.
        seed_index: u32,
    },
    /// The output directory cannot be created or written.
    #[error("cannot create or write output directory {}: {source}", path.display())]
    OutDir {
        /// The directory.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// A new batch (no `--resume`) or a merge into a directory that already holds jobs.
    #[error(
        "{} already holds {files} finished job file(s): {}",
        path.display(),
        if *merging {
            "merge into a new output directory"
        } else {
            "pass --resume to continue that batch, or choose another output directory"
        }
    )]
    OutDirInUse {
        /// The output directory.
        path: PathBuf,
        /// Job files found there.
        files: usize,
        /// Whether a merge (which cannot resume) was to write there.
        merging: bool,
    },
    /// `--resume` with other scenarios, seeds or shard than the batch in the directory.
    #[error(
        "{} holds a batch of other jobs ({theirs} jobs{}, this one has {ours}{}): --resume needs \
         the scenarios, --seeds and --shard the batch was started with",
        path.display(),
        shard_text(*their_shard),
        shard_text(*our_shard)
    )]
    PlanChanged {
        /// The directory's `batch.json`.
        path: PathBuf,
        /// Jobs in the directory's plan.
        theirs: usize,
        /// Its shard.
        their_shard: Option<Shard>,
        /// Jobs in this batch.
        ours: usize,
        /// This batch's shard.
        our_shard: Option<Shard>,
    },
    /// A scenario whose fingerprint differs from the one its results were made with.
    #[error(
        "scenario {name:?} has changed since the results in {} were made (its file, world or \
         parameters, or its parts' default parameters): its old and new runs would be mixed; start a new \
         folder, or restore the scenario",
        path.display()
    )]
    ScenarioChanged {
        /// The `batch.json` holding the old fingerprint.
        path: PathBuf,
        /// The scenario's name.
        name: String,
    },
    /// A file cannot be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// A file or directory cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file or directory.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// A job or plan file that is not what this build wrote (a complete file is only ever
    /// renamed into place, so this means it was changed by something else).
    #[error("corrupt batch file {}: {reason} (delete it to run that job again)", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// Serializing an output failed.
    #[error("cannot encode {}: {reason}", path.display())]
    Encode {
        /// The file being written.
        path: PathBuf,
        /// The encoder's reason.
        reason: String,
    },
    /// A merge input without `batch.json`.
    #[error("{} is not a batch output directory (it has no batch.json)", path.display())]
    NotABatchDir {
        /// The directory.
        path: PathBuf,
    },
    /// `merge` without inputs.
    #[error("nothing to merge: give at least one batch output directory")]
    NoInputs,
    /// The same job with different results (or seeds) in two merge inputs.
    #[error("{job} differs between {} and {}", first.display(), second.display())]
    ConflictingJob {
        /// The job.
        job: JobId,
        /// Where it was first found.
        first: PathBuf,
        /// Where it differs.
        second: PathBuf,
    },
    /// Merge inputs of different batches, sweeps or characterizations (only batches mix).
    #[error(
        "{} holds {first_holds} but {} holds {second_holds}: merge the shards of one sweep or \
         characterization at a time, and batches apart from them",
        first.display(),
        second.display()
    )]
    MixedInputs {
        /// The first input.
        first: PathBuf,
        /// What it holds.
        first_holds: String,
        /// An input that holds something else.
        second: PathBuf,
        /// What that one holds.
        second_holds: String,
    },
    /// The thread pool cannot be started.
    #[error("cannot start {threads} worker threads: {reason}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// The system's reason.
        reason: String,
    },
}

impl BatchError {
    /// Whether the arguments or the given directories are at fault (the CLI's exit status 2),
    /// rather than the system during the batch (I/O after the start, threads: exit status 1).
    pub fn is_bad_input(&self) -> bool {
        !matches!(
            self,
            Self::Write { .. } | Self::Read { .. } | Self::Encode { .. } | Self::ThreadPool { .. }
        )
    }
}

fn shard_text(shard: Option<Shard>) -> String {
    shard.map_or_else(String::new, |s| format!(", shard {s}"))
}

/// `jobs` sorted by (setting, scenario name, seed index), checked for duplicates.
fn sorted_unique(jobs: &[Job]) -> Result<Vec<&Job>, BatchError> {
    let mut sorted: Vec<&Job> = jobs.iter().collect();
    sorted.sort_by(|a, b| {
        (a.setting, &a.scenario_name, a.site, a.seed_index).cmp(&(
            b.setting,
            &b.scenario_name,
            b.site,
            b.seed_index,
        ))
    });
    for pair in sorted.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if a.setting != b.setting || a.scenario_name != b.scenario_name {
            continue;
        }
        if a.scenario_path != b.scenario_path {
            return Err(BatchError::DuplicateScenario {
                name: a.scenario_name.clone(),
                first: a.scenario_path.clone(),
                second: b.scenario_path.clone(),
            });
        }
        if a.site == b.site && a.seed_index == b.seed_index {
            return Err(BatchError::DuplicateJob {
                scenario: a.scenario_name.clone(),
                seed_index: a.seed_index,
            });
        }
    }
    Ok(sorted)
}

/// Runs `jobs` (the whole batch; `opts.shard` picks this machine's slice) with `run` on a
/// pool of `opts.threads` threads, writes each finished job's file the moment it finishes,
/// then rebuilds the aggregates in `opts.out_dir` from the job files. A failing job does not
/// stop the batch: it is reported in [`BatchReport::failed`] and has no file, so `--resume`
/// runs it again.
pub fn run_batch<F>(
    jobs: &[Job],
    opts: &BatchOptions,
    progress: &dyn Progress,
    run: F,
) -> Result<BatchReport, BatchError>
where
    F: Fn(&Job) -> Result<RunSummary, String> + Sync,
{
    let (mut report, records) = run_stored(jobs, None, opts, progress, &run)?;
    report.rows = output::write_aggregates(&opts.out_dir, &records)?;
    Ok(report)
}

/// Runs this shard's jobs of a sweep or characterization as [`run_batch`] does (each
/// finished job's file written at once, `opts.resume` continues a killed shard), without the
/// batch's aggregates: [`merge`] joins the shards and the study writes its outputs.
/// [`BatchReport::rows`] is 0.
pub fn run_study_shard<F>(
    jobs: &[Job],
    study: &Study,
    opts: &BatchOptions,
    progress: &dyn Progress,
    run: F,
) -> Result<BatchReport, BatchError>
where
    F: Fn(&Job) -> Result<RunSummary, String> + Sync,
{
    run_stored(jobs, Some(study), opts, progress, &run).map(|(report, _)| report)
}

/// The job store's part of [`run_batch`] and [`run_study_shard`]: plans, checks a resumed
/// directory, runs and saves the jobs; returns the report without rows and this directory's
/// job records, sorted.
fn run_stored<F>(
    jobs: &[Job],
    study: Option<&Study>,
    opts: &BatchOptions,
    progress: &dyn Progress,
    run: &F,
) -> Result<(BatchReport, Vec<JobRecord>), BatchError>
where
    F: Fn(&Job) -> Result<RunSummary, String> + Sync,
{
    if jobs.is_empty() {
        return Err(BatchError::NoJobs);
    }
    let shard = opts
        .shard
        .map(|s| Shard::new(s.index, s.count))
        .transpose()?;
    let sorted = sorted_unique(jobs)?;
    let mine: Vec<&Job> = sorted
        .iter()
        .enumerate()
        .filter(|(k, _)| shard.is_none_or(|s| s.holds(*k)))
        .map(|(_, job)| *job)
        .collect();

    let out = opts.out_dir.as_path();
    let jobs_dir = store::create_dirs(out)?;
    let mut scenarios = BTreeMap::new();
    for job in &sorted {
        if !scenarios.contains_key(&job.scenario_name) {
            let fingerprint = scenario_fingerprint(&job.scenario_path);
            scenarios.insert(job.scenario_name.clone(), fingerprint);
        }
    }
    let plan = PlanFile {
        version: FORMAT_VERSION,
        shard,
        study: study.cloned(),
        jobs: sorted.iter().map(|j| j.id()).collect(),
        scenarios,
    };
    let plan_path = out.join(store::PLAN_FILE);
    if opts.resume && plan_path.exists() {
        let theirs = store::read_plan(out)?;
        if let Some(name) = changed_scenario(&theirs.scenarios, &plan.scenarios) {
            return Err(BatchError::ScenarioChanged {
                path: plan_path,
                name,
            });
        }
        if theirs.jobs != plan.jobs || theirs.shard != plan.shard || theirs.study != plan.study {
            return Err(BatchError::PlanChanged {
                path: plan_path,
                theirs: theirs.jobs.len(),
                their_shard: theirs.shard,
                ours: plan.jobs.len(),
                our_shard: plan.shard,
            });
        }
    } else if !opts.resume {
        let files = store::job_files(&jobs_dir)?.len();
        if files > 0 {
            return Err(BatchError::OutDirInUse {
                path: out.to_path_buf(),
                files,
                merging: false,
            });
        }
    }
    // What a killed batch left half-written: those jobs never finished.
    crate::io::output::remove_stale_temps(&jobs_dir);
    // The first write into the directory: failing here means it is not writable.
    store::write_atomic(&plan_path, &store::to_json(&plan, &plan_path)?).map_err(|e| match e {
        BatchError::Write { source, .. } => BatchError::OutDir {
            path: out.to_path_buf(),
            source,
        },
        other => other,
    })?;

    let mut todo = Vec::with_capacity(mine.len());
    for job in &mine {
        let path = jobs_dir.join(store::job_file_name(&job.id()));
        if opts.resume && path.exists() {
            store::read_job(&path, Some(&job.id()))?;
        } else {
            todo.push(*job);
        }
    }
    let skipped = mine.len() - todo.len();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(pool_threads(opts.threads, todo.len()))
        .build()
        .map_err(|e| BatchError::ThreadPool {
            threads: opts.threads,
            reason: e.to_string(),
        })?;
    progress.start(mine.len() as u64, skipped as u64);
    let outcomes: Vec<Option<JobFailure>> = pool.install(|| {
        todo.par_iter()
            .map(|job| run_and_save(job, &jobs_dir, progress, run).err())
            .collect()
    });
    progress.finish();
    let failed: Vec<JobFailure> = outcomes.into_iter().flatten().collect();

    let mut records = Vec::with_capacity(mine.len());
    for job in &mine {
        let id = job.id();
        let path = jobs_dir.join(store::job_file_name(&id));
        if path.exists() {
            records.push(store::read_job(&path, Some(&id))?);
        }
    }
    let report = BatchReport {
        out_dir: out.to_path_buf(),
        planned: mine.len(),
        ran: todo.len() - failed.len(),
        skipped,
        missing: failed.iter().map(|f| f.job.clone()).collect(),
        failed,
        rows: 0,
    };
    Ok((report, records))
}

/// Runs one job and writes its file; any failure (the run's, a summary of another job, an
/// I/O error) is the job's failure, reported to `progress`.
fn run_and_save<F>(
    job: &Job,
    jobs_dir: &Path,
    progress: &dyn Progress,
    run: &F,
) -> Result<(), JobFailure>
where
    F: Fn(&Job) -> Result<RunSummary, String>,
{
    let id = job.id();
    let path = jobs_dir.join(store::job_file_name(&id));
    let saved = run(job).and_then(|summary| {
        if summary.scenario != job.scenario_name || summary.seed != job.seed {
            return Err(format!(
                "the run returned the summary of scenario {:?} seed {}",
                summary.scenario, summary.seed
            ));
        }
        let record = JobRecord {
            version: FORMAT_VERSION,
            job: id.clone(),
            summary,
        };
        store::to_json(&record, &path)
            .and_then(|bytes| store::write_atomic(&path, &bytes))
            .map_err(|e| e.to_string())?;
        Ok(record.summary)
    });
    match saved {
        Ok(summary) => {
            progress.job_done(job, &summary);
            Ok(())
        }
        Err(error) => {
            progress.job_failed(job, &error);
            Err(JobFailure { job: id, error })
        }
    }
}

/// What [`merge`] joined.
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    /// The merge's report; for a study, `rows` is 0.
    pub report: BatchReport,
    /// The sweep or characterization the inputs hold; `None` for batches.
    pub study: Option<Study>,
    /// For a study, every merged job and its run, sorted by [`JobId`]; empty for batches
    /// (their aggregates are written).
    pub jobs: Vec<(JobId, RunSummary)>,
}

/// A job's key in a plan (setting, scenario, site, seed index): everything but its seed,
/// which must agree wherever the key occurs.
type PlanKey = (Option<u32>, String, Option<u64>, u32);

/// A job's key in a plan: everything but its seed, which must agree wherever the key occurs.
fn plan_key(id: &JobId) -> PlanKey {
    (id.setting, id.scenario.clone(), id.site, id.seed_index)
}

/// Merges output directories of the job store — the shards of one batch, or several
/// batches; or the shards of one sweep or characterization — into `out`: copies their job
/// files into `out/jobs` and writes the union of their plans. For batches it rebuilds the
/// aggregates, byte-identical to the outputs of the unsharded batch once every shard is
/// merged; for a study it returns the jobs ([`Merged::jobs`]) for the study to write its
/// outputs. [`BatchReport::missing`] lists planned jobs no input holds. Inputs that hold
/// different studies, or a study and a batch, are an error naming two of them.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<Merged, BatchError> {
    let Some(first) = inputs.first() else {
        return Err(BatchError::NoInputs);
    };
    let study = store::read_plan(first)?.study;
    // Every input's scenario fingerprints, which must agree.
    let mut fingerprints: BTreeMap<String, String> = BTreeMap::new();
    // The union of the plans; the same key must have the same seed everywhere.
    let mut plan: BTreeMap<PlanKey, (JobId, &Path)> = BTreeMap::new();
    let mut found: BTreeMap<PlanKey, (JobRecord, PathBuf)> = BTreeMap::new();
    for dir in inputs {
        let dir_plan = store::read_plan(dir)?;
        if let Some(name) = changed_scenario(&fingerprints, &dir_plan.scenarios) {
            return Err(BatchError::ScenarioChanged {
                path: dir.join(store::PLAN_FILE),
                name,
            });
        }
        fingerprints.extend(dir_plan.scenarios.clone());
        if dir_plan.study != study {
            return Err(BatchError::MixedInputs {
                first: first.clone(),
                first_holds: holds_text(study.as_ref()),
                second: dir.clone(),
                second_holds: holds_text(dir_plan.study.as_ref()),
            });
        }
        for id in dir_plan.jobs {
            let key = plan_key(&id);
            if let Some((known, first)) = plan.get(&key) {
                if *known != id {
                    return Err(BatchError::ConflictingJob {
                        job: id,
                        first: first.join(store::PLAN_FILE),
                        second: dir.join(store::PLAN_FILE),
                    });
                }
            } else {
                plan.insert(key, (id, dir));
            }
        }
        for path in store::job_files(&dir.join(store::JOBS_DIR))? {
            let record = store::read_job(&path, None)?;
            let key = plan_key(&record.job);
            let belongs = plan.get(&key).is_some_and(|(id, _)| *id == record.job);
            let named = path
                .file_name()
                .is_some_and(|n| n.to_string_lossy() == store::job_file_name(&record.job));
            if !belongs || !named {
                return Err(BatchError::Corrupt {
                    reason: format!(
                        "holds {}, which {}",
                        record.job,
                        if belongs {
                            "has another file name"
                        } else {
                            "is not in the batch's plan (batch.json)"
                        }
                    ),
                    path,
                });
            }
            match found.get(&key) {
                Some((known, first)) => {
                    if known.without_wall_time() != record.without_wall_time() {
                        return Err(BatchError::ConflictingJob {
                            job: record.job,
                            first: first.clone(),
                            second: path,
                        });
                    }
                }
                None => {
                    found.insert(key, (record, path));
                }
            }
        }
    }

    let jobs_dir = store::create_dirs(out)?;
    let files = store::job_files(&jobs_dir)?.len();
    if files > 0 {
        return Err(BatchError::OutDirInUse {
            path: out.to_path_buf(),
            files,
            merging: true,
        });
    }
    for (record, source) in found.values() {
        let bytes = std::fs::read(source).map_err(|e| BatchError::Read {
            path: source.clone(),
            source: e,
        })?;
        store::write_atomic(&jobs_dir.join(store::job_file_name(&record.job)), &bytes)?;
    }
    let merged_plan = PlanFile {
        version: FORMAT_VERSION,
        shard: None,
        study: study.clone(),
        jobs: plan.values().map(|(id, _)| id.clone()).collect(),
        scenarios: fingerprints,
    };
    let plan_path = out.join(store::PLAN_FILE);
    store::write_atomic(&plan_path, &store::to_json(&merged_plan, &plan_path)?)?;
    let records: Vec<JobRecord> = found.into_values().map(|(r, _)| r).collect();
    let rows = if study.is_none() {
        output::write_aggregates(out, &records)?
    } else {
        0
    };
    let missing: Vec<JobId> = merged_plan
        .jobs
        .iter()
        .filter(|id| records.binary_search_by(|r| r.job.cmp(id)).is_err())
        .cloned()
        .collect();
    let report = BatchReport {
        out_dir: out.to_path_buf(),
        planned: merged_plan.jobs.len(),
        ran: 0,
        skipped: records.len(),
        failed: Vec::new(),
        missing,
        rows,
    };
    let jobs = if study.is_some() {
        records.into_iter().map(|r| (r.job, r.summary)).collect()
    } else {
        Vec::new()
    };
    Ok(Merged {
        report,
        study,
        jobs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Known-answer values from an independent implementation (Python, from the published
    /// FNV-1a and SplitMix64 definitions, which give FNV-1a-64("a") = 0xaf63dc4c8601ec8c and
    /// 0xe220a8397b1dcdaf as the first SplitMix64 output from state 0).
    #[test]
    fn job_seed_matches_an_independent_implementation() {
        assert_eq!(splitmix64_mix(SPLITMIX_GAMMA), 0xe220_a839_7b1d_cdaf);
        assert_eq!(job_seed("a", 0), 3_348_254_856_819_568);
        assert_eq!(job_seed("e1-straight-high", 0), 1_792_382_956_917_382);
        assert_eq!(job_seed("e1-straight-high", 1), 5_743_271_600_441_441);
    }

    #[test]
    fn shard_parses_and_explains_errors() {
        assert_eq!(
            "1/4".parse::<Shard>().unwrap(),
            Shard { index: 1, count: 4 }
        );
        assert_eq!(
            " 0 / 1 ".parse::<Shard>().unwrap(),
            Shard { index: 0, count: 1 }
        );
        for (text, needle) in [
            ("3/2", "must be below the shard count 2"),
            ("2/2", "numbered from 0 to 1"),
            ("0/0", "at least 1"),
            ("1", "expected I/N"),
            ("-1/2", "index I is not a whole number"),
            ("a/b", "index I is not a whole number"),
            ("1/x", "count N is not a whole number"),
        ] {
            let err = text.parse::<Shard>().unwrap_err().to_string();
            assert!(err.contains(&format!("{text:?}")), "{err}");
            assert!(err.contains(needle), "{text}: {err}");
        }
    }
}
