//! ASA tuning sweeps (`feel sweep SWEEP.ron`, docs/tuning.md): every point of a grid over the
//! ASA parameters and/or over fixed sensor rates is run on the same scenarios and seeds, and
//! scored by the mean RMSE of the primary estimator and the mean sensing energy; the Pareto
//! front of the two and the cheapest setting within an accuracy budget follow.
//!
//! Output directory `DIR`: `points.csv` (every grid point), `pareto.csv` (the non-dominated
//! points), `pareto.png`, `recommended.ron` (the recommended setting as a ready `asa:` block).
//!
//! Seeds are paired: run k of a scenario uses [`job_seed`]`(scenario name, k)` at every grid
//! point — the seeds `feel batch` gives it — so two points differ only by their setting.
//! The paper's Fig. 5 characterization is in [`characterize`].
//!
//! Scale-out (docs/scale-out.md): with `--shard I/N` a machine runs only its share of the
//! settings × scenarios × seeds and keeps each finished job in the batch's job store
//! (`DIR/jobs/`, `DIR/batch.json`, resumable with `--resume`); `feel merge` joins the shards
//! ([`crate::study::batch::merge`]) and [`write_merged`] writes from them exactly the outputs
//! the unsharded sweep writes.

pub mod characterize;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use feel_fusion::{AsaParams, RateParams};
use rayon::prelude::*;
use serde::Deserialize;

use crate::error::{LoadError, parse_ron, read_text};
use crate::run::summary::{RunSummary, percent_to_tenths};
use crate::scenario::{
    MIN_RATE_HZ, RADAR_MAX_HZ, Scenario, SensorSettings, UWB_MAX_HZ, load_scenario,
};
use crate::study::batch::stats::Stats;
use crate::study::batch::{
    self, BatchError, BatchOptions, BatchReport, JobId, Merged, Progress, Study, StudyKind,
    check_job_count, job_seed,
};
use crate::study::plot::{self, Guide, Mark, Panel, PlotError, Series};

pub use characterize::{
    Characterization, CharacterizeSpec, CurvePoint, characterize, characterize_shard,
    load_characterize, threshold_rate,
};

/// Why a sweep could not be loaded, run or written. Every variant names the file or the run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file could not be read or parsed (file:line:column and the parser's message,
    /// which names an unknown field and lists the allowed ones), or a value in it (or an
    /// option) is out of range.
    #[error(transparent)]
    File(Box<LoadError>),
    /// A scenario the sweep names could not be loaded.
    #[error("{}: field `{field}`: {source}", sweep.display())]
    Scenario {
        /// The sweep file.
        sweep: PathBuf,
        /// `scenarios[i]`.
        field: String,
        /// The scenario loader's error (names the scenario file).
        source: Box<LoadError>,
    },
    /// A run failed or returned an unusable summary.
    #[error("{what}: {error}")]
    Run {
        /// Which run: grid point, scenario, seed index and seed.
        what: String,
        /// The run's error.
        error: String,
    },
    /// An output file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The thread pool could not be started.
    #[error("cannot start {threads} worker threads: {reason}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// The system's reason.
        reason: String,
    },
    /// The job store of a sharded run or of a merge refused (names the directory or file).
    #[error(transparent)]
    Store(#[from] BatchError),
    /// Merged shards of a study that lack some of its jobs.
    #[error(
        "{}: {missing} job(s) of the study are in no input, the first {first}: run or resume \
         their shards (`--resume`), then merge again into a new directory",
        out.display()
    )]
    Incomplete {
        /// The merge's output directory.
        out: PathBuf,
        /// Jobs missing.
        missing: usize,
        /// The first of them.
        first: JobId,
    },
    /// The study file read by the merge is not the one the shards ran.
    #[error(
        "{}: the file no longer matches the shards' plan ({reason}): merge with the study file \
         the shards were run with",
        file.display()
    )]
    StudyChanged {
        /// The study file.
        file: PathBuf,
        /// What differs.
        reason: String,
    },
}

impl SweepError {
    /// Whether the input (file, arguments, directories) is at fault: the CLI's exit status 2.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::File(_) | Self::Scenario { .. } | Self::StudyChanged { .. } => true,
            Self::Store(e) => e.is_bad_input(),
            _ => false,
        }
    }
}

/// One setting of the sensors: ASA with parameters, or fixed rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Setting {
    /// ASA on with these parameters; the run starts at the maximum rates (paper §III-C).
    Asa(AsaParams),
    /// ASA off, fixed rates.
    Fixed {
        /// UWB rate, Hz.
        uwb_hz: f64,
        /// Radar frame rate, Hz.
        radar_hz: f64,
    },
}

impl Setting {
    /// Puts the setting into `scenario` (its `asa` and `sensors`).
    pub fn apply(&self, scenario: &mut Scenario) {
        match *self {
            Setting::Asa(p) => {
                scenario.asa = Some(p);
                scenario.sensors = SensorSettings {
                    uwb_rate_hz: p.uwb.max_hz,
                    radar_rate_hz: p.radar.max_hz,
                };
            }
            Setting::Fixed { uwb_hz, radar_hz } => {
                scenario.asa = None;
                scenario.sensors = SensorSettings {
                    uwb_rate_hz: uwb_hz,
                    radar_rate_hz: radar_hz,
                };
            }
        }
    }

    /// The setting as scenario-file RON, ready to paste into a `Scenario(...)`: an `asa:`
    /// block, or `asa: None` with the fixed `sensors:` rates.
    pub fn ron_block(&self) -> String {
        match self {
            Setting::Asa(p) => asa_ron(p),
            Setting::Fixed { uwb_hz, radar_hz } => format!(
                "asa: None,\nsensors: (uwb: (rate_hz: {uwb_hz:?}), radar: (rate_hz: {radar_hz:?})),\n"
            ),
        }
    }

    /// One line: ASA's θ', d', T and γ's, or the fixed rates.
    pub fn summary(&self) -> String {
        match self {
            Setting::Asa(p) => format!(
                "ASA θ' {}°, d' {} m, T {} s, γ_u {} Hz, γ_r {} Hz",
                p.theta_deg, p.near_m, p.period_s, p.uwb.gamma_hz, p.radar.gamma_hz
            ),
            Setting::Fixed { uwb_hz, radar_hz } => format!("fixed {uwb_hz} Hz / {radar_hz} Hz"),
        }
    }

    /// `asa` or `fixed`.
    pub fn kind(&self) -> &'static str {
        match self {
            Setting::Asa(_) => "asa",
            Setting::Fixed { .. } => "fixed",
        }
    }
}

/// `asa: Some((...)),` for a scenario file (floats always with a decimal point).
pub(crate) fn asa_ron(p: &AsaParams) -> String {
    let rate = |r: &RateParams| {
        format!(
            "(min_hz: {:?}, gamma_hz: {:?}, max_hz: {:?})",
            r.min_hz, r.gamma_hz, r.max_hz
        )
    };
    let default = AsaParams::default();
    // The calm-period law is written only where it differs from the paper's.
    let law = |r: &RateParams, d: &RateParams| {
        if r.m == d.m && r.c_hz == d.c_hz {
            String::new()
        } else {
            format!(" // m: {:?}, c_hz: {:?}", r.m, r.c_hz)
        }
    };
    format!(
        "asa: Some((\n    theta_deg: {:?},\n    near_m: {:?},\n    period_s: {:?},\n    uwb: {},{}\n    radar: {},{}\n)),\n",
        p.theta_deg,
        p.near_m,
        p.period_s,
        rate(&p.uwb),
        law(&p.uwb, &default.uwb),
        rate(&p.radar),
        law(&p.radar, &default.radar),
    )
}

/// A validated sweep file.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSpec {
    /// Name (default: the file name).
    pub name: String,
    /// The sweep file.
    pub path: PathBuf,
    /// The scenarios every point runs, loaded (names unique).
    pub scenarios: Vec<Scenario>,
    /// Runs per scenario and point, ≥ 1.
    pub seeds: u32,
    /// The grid: the ASA points (in file order of the axes, last axis fastest), then the
    /// fixed-rate points (UWB slower, radar faster).
    pub points: Vec<Setting>,
    /// ASA combinations left out because they break 0 < f_min < γ < f_max.
    pub skipped: usize,
    /// What the recommended point's upper 95 % bound of the mean RMSE is held to.
    pub budget: AccuracyBudget,
}

/// A sweep's accuracy budget (`budget: (...)` of the sweep file, one of its two fields).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AccuracyBudget {
    /// The mean RMSE, m (`rmse_m`): a figure the site must meet.
    Rmse(f64),
    /// The mean RMSE above that of the same scenarios and seeds at the maximum rates (10 Hz,
    /// 130 Hz), m (`above_max_rates_m`): what lowering the rates may cost. 0.01 is the paper's
    /// tolerance for γ_u and γ_r (§IV-A, Fig. 5: the lowest rate within 1 cm of the maximum
    /// rate's RMSE).
    AboveMaxRates(f64),
}

impl AccuracyBudget {
    /// The budget on the mean RMSE, m, when the maximum-rate runs' mean RMSE is
    /// `max_rates_rmse_m`.
    pub fn rmse_m(self, max_rates_rmse_m: f64) -> f64 {
        match self {
            Self::Rmse(rmse_m) => rmse_m,
            Self::AboveMaxRates(margin_m) => max_rates_rmse_m + margin_m,
        }
    }

    /// The budget as the file states it, in words.
    fn stated(self) -> String {
        match self {
            Self::Rmse(rmse_m) => format!("a mean RMSE of at most {:.2} cm", rmse_m * 100.0),
            Self::AboveMaxRates(margin_m) => format!(
                "a mean RMSE at most {:.2} cm above the same runs at the maximum rates",
                margin_m * 100.0
            ),
        }
    }

    /// The budget `rmse_m` (= [`Self::rmse_m`]) in words: "12.00 cm", or "14.64 cm, the
    /// maximum rates' 13.64 cm + 1.00 cm".
    fn describe(self, rmse_m: f64) -> String {
        match self {
            Self::Rmse(_) => format!("{:.2} cm", rmse_m * 100.0),
            Self::AboveMaxRates(margin_m) => format!(
                "{:.2} cm, the maximum rates' {:.2} cm + {:.2} cm",
                rmse_m * 100.0,
                (rmse_m - margin_m) * 100.0,
                margin_m * 100.0
            ),
        }
    }
}

/// `Sweep(...)` as written.
#[derive(Debug, Deserialize)]
#[serde(rename = "Sweep", deny_unknown_fields)]
struct SweepFile {
    #[serde(default)]
    name: Option<String>,
    scenarios: Vec<String>,
    #[serde(default = "default_seeds")]
    seeds: u32,
    #[serde(default)]
    asa: Option<AsaGrid>,
    #[serde(default)]
    fixed: Option<FixedGrid>,
    budget: Budget,
}

/// Runs per scenario and point when the file does not say.
fn default_seeds() -> u32 {
    3
}

/// The ASA axes; an axis left out holds the paper's value (DESIGN.md, §IV-A/B).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct AsaGrid {
    #[serde(default)]
    theta_deg: Option<Vec<f64>>,
    #[serde(default)]
    near_m: Option<Vec<f64>>,
    #[serde(default)]
    period_s: Option<Vec<f64>>,
    #[serde(default)]
    uwb: RateGrid,
    #[serde(default)]
    radar: RateGrid,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RateGrid {
    #[serde(default)]
    min_hz: Option<Vec<f64>>,
    #[serde(default)]
    gamma_hz: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FixedGrid {
    #[serde(default)]
    uwb_hz: Option<Vec<f64>>,
    #[serde(default)]
    radar_hz: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Budget {
    #[serde(default)]
    rmse_m: Option<f64>,
    #[serde(default)]
    above_max_rates_m: Option<f64>,
}

/// Helpers that check values of one file and name it, with the field's line, in errors.
pub(crate) struct Checker<'a> {
    pub(crate) path: &'a Path,
    pub(crate) text: &'a str,
}

impl Checker<'_> {
    pub(crate) fn invalid(
        &self,
        field: &str,
        value: impl std::fmt::Display,
        allowed: &str,
    ) -> SweepError {
        SweepError::File(Box::new(
            crate::error::invalid(self.path, field, value, allowed).located(self.path, self.text),
        ))
    }

    /// The budget: exactly one of its fields, `rmse_m` > 0 or `above_max_rates_m` ≥ 0, m.
    fn budget(&self, budget: &Budget) -> Result<AccuracyBudget, SweepError> {
        match (budget.rmse_m, budget.above_max_rates_m) {
            (Some(rmse_m), None) if rmse_m.is_finite() && rmse_m > 0.0 => {
                Ok(AccuracyBudget::Rmse(rmse_m))
            }
            (Some(rmse_m), None) => {
                Err(self.invalid("budget.rmse_m", rmse_m, "allowed: a number > 0, m"))
            }
            (None, Some(margin_m)) if margin_m.is_finite() && margin_m >= 0.0 => {
                Ok(AccuracyBudget::AboveMaxRates(margin_m))
            }
            (None, Some(margin_m)) => Err(self.invalid(
                "budget.above_max_rates_m",
                margin_m,
                "allowed: a number ≥ 0, m",
            )),
            (rmse_m, _) => Err(self.invalid(
                "budget",
                if rmse_m.is_some() {
                    "both fields"
                } else {
                    "no field"
                },
                "allowed: one of `rmse_m` (the mean RMSE, m) and `above_max_rates_m` (the mean \
                 RMSE above the same runs at the maximum rates, m)",
            )),
        }
    }

    /// Each value finite, > 0, at least `min` and at most `max`; at least one value.
    pub(crate) fn rates(
        &self,
        field: &str,
        values: &[f64],
        (min, max): (f64, f64),
        unit: &str,
    ) -> Result<Vec<f64>, SweepError> {
        if values.is_empty() {
            return Err(self.invalid(field, "[]", "allowed: at least one value"));
        }
        for (i, &v) in values.iter().enumerate() {
            if !(v.is_finite() && v > 0.0 && v >= min && v <= max) {
                let allowed = match (min > 0.0, max < f64::MAX) {
                    (true, true) => format!("allowed: {min} to {max} {unit}"),
                    (true, false) => format!("allowed: at least {min} {unit}"),
                    (false, true) => format!("allowed: a number > 0 and ≤ {max} {unit}"),
                    (false, false) => format!("allowed: a number > 0, {unit}"),
                };
                return Err(self.invalid(&format!("{field}[{i}]"), v, &allowed));
            }
        }
        Ok(values.to_vec())
    }

    /// Loads the scenarios (paths relative to the file); names must be unique.
    pub(crate) fn scenarios(&self, written: &[String]) -> Result<Vec<Scenario>, SweepError> {
        if written.is_empty() {
            return Err(self.invalid("scenarios", "[]", "allowed: at least one scenario file"));
        }
        let dir = self.path.parent().unwrap_or_else(|| Path::new(""));
        let mut out: Vec<Scenario> = Vec::with_capacity(written.len());
        for (i, w) in written.iter().enumerate() {
            let s = load_scenario(&dir.join(w)).map_err(|source| SweepError::Scenario {
                sweep: self.path.to_path_buf(),
                field: format!("scenarios[{i}]"),
                source: Box::new(source),
            })?;
            if out.iter().any(|o| o.name == s.name) {
                return Err(self.invalid(
                    &format!("scenarios[{i}]"),
                    format!("{w:?} (name {:?})", s.name),
                    "allowed: scenarios with different names (seeds derive from the name)",
                ));
            }
            out.push(s);
        }
        Ok(out)
    }

    pub(crate) fn seeds(&self, seeds: u32) -> Result<u32, SweepError> {
        if seeds == 0 {
            return Err(self.invalid("seeds", 0, "allowed: at least 1 run per scenario"));
        }
        Ok(seeds)
    }
}

/// An error when `text` (the file at `path`) is a file of the other kind, told by its first
/// identifier: `kind` is that identifier and what to call such a file, `allowed` what the
/// command takes instead. The error names the identifier's line.
pub(crate) fn refuse_kind(
    path: &Path,
    text: &str,
    (kind, what): (&str, &str),
    allowed: &str,
) -> Result<(), SweepError> {
    match crate::error::first_identifier_at(text) {
        Some((ident, line)) if ident == kind => {
            Err(SweepError::File(Box::new(LoadError::Invalid {
                path: path.to_path_buf(),
                line: Some(line),
                field: kind.to_owned(),
                value: what.to_owned(),
                allowed: allowed.to_owned(),
            })))
        }
        _ => Ok(()),
    }
}

/// Loads and validates a sweep file and the scenarios it names.
pub fn load_sweep(path: &Path) -> Result<SweepSpec, SweepError> {
    let text = read_text(path).map_err(|e| SweepError::File(Box::new(e)))?;
    refuse_kind(
        path,
        &text,
        ("Characterize", "a characterization file"),
        "allowed here: a `Sweep(...)` file; run a `Characterize(...)` file with \
         `feel sweep --characterize FILE`",
    )?;
    let file: SweepFile = parse_ron(path, &text).map_err(|e| SweepError::File(Box::new(e)))?;
    let check = Checker { path, text: &text };
    let scenarios = check.scenarios(&file.scenarios)?;
    let seeds = check.seeds(file.seeds)?;
    let budget = check.budget(&file.budget)?;
    let (mut points, skipped) = match &file.asa {
        Some(grid) => asa_points(&check, grid)?,
        None => (Vec::new(), 0),
    };
    if let Some(fixed) = &file.fixed {
        let uwb = check.rates(
            "fixed.uwb_hz",
            fixed.uwb_hz.as_deref().unwrap_or(&[UWB_MAX_HZ]),
            (MIN_RATE_HZ, UWB_MAX_HZ),
            "Hz (DWM1001)",
        )?;
        let radar = check.rates(
            "fixed.radar_hz",
            fixed.radar_hz.as_deref().unwrap_or(&[RADAR_MAX_HZ]),
            (MIN_RATE_HZ, RADAR_MAX_HZ),
            "Hz (AWR1843)",
        )?;
        for &uwb_hz in &uwb {
            for &radar_hz in &radar {
                points.push(Setting::Fixed { uwb_hz, radar_hz });
            }
        }
    }
    if file.asa.is_none() && file.fixed.is_none() {
        return Err(check.invalid(
            "asa",
            "missing",
            "allowed: an `asa: (...)` grid, a `fixed: (...)` grid, or both",
        ));
    }
    if points.is_empty() {
        return Err(check.invalid(
            "asa",
            format!("{skipped} combinations, none with f_min < γ < f_max"),
            "allowed: at least one combination with min_hz < gamma_hz < max_hz per sensor",
        ));
    }
    check_job_count(
        points.len() as u64 * scenarios.len() as u64 * u64::from(seeds),
        "grid points × scenarios × seeds",
    )?;
    Ok(SweepSpec {
        name: file
            .name
            .unwrap_or_else(|| crate::site::world::file_stem(path)),
        path: path.to_path_buf(),
        scenarios,
        seeds,
        points,
        skipped,
        budget,
    })
}

/// The ASA grid points (cartesian product of the axes) and how many combinations broke the
/// rate order and were left out.
fn asa_points(check: &Checker<'_>, grid: &AsaGrid) -> Result<(Vec<Setting>, usize), SweepError> {
    let paper = AsaParams::default();
    let axis = |field: &str, values: &Option<Vec<f64>>, paper: f64, max: f64, unit: &str| {
        values
            .as_deref()
            .map_or(Ok(vec![paper]), |v| check.rates(field, v, (0.0, max), unit))
    };
    let min_rate_axis = |field: &str, values: &Option<Vec<f64>>, paper: f64, max: f64| {
        values.as_deref().map_or(Ok(vec![paper]), |v| {
            check.rates(field, v, (MIN_RATE_HZ, max), "Hz (paper §III-C)")
        })
    };
    let theta = axis(
        "asa.theta_deg",
        &grid.theta_deg,
        paper.theta_deg,
        180.0,
        "°",
    )?;
    let near = axis("asa.near_m", &grid.near_m, paper.near_m, f64::MAX, "m")?;
    let period = axis(
        "asa.period_s",
        &grid.period_s,
        paper.period_s,
        f64::MAX,
        "s",
    )?;
    let u_min = min_rate_axis(
        "asa.uwb.min_hz",
        &grid.uwb.min_hz,
        paper.uwb.min_hz,
        UWB_MAX_HZ,
    )?;
    let u_gamma = axis(
        "asa.uwb.gamma_hz",
        &grid.uwb.gamma_hz,
        paper.uwb.gamma_hz,
        UWB_MAX_HZ,
        "Hz",
    )?;
    let r_min = min_rate_axis(
        "asa.radar.min_hz",
        &grid.radar.min_hz,
        paper.radar.min_hz,
        RADAR_MAX_HZ,
    )?;
    let r_gamma = axis(
        "asa.radar.gamma_hz",
        &grid.radar.gamma_hz,
        paper.radar.gamma_hz,
        RADAR_MAX_HZ,
        "Hz",
    )?;
    let mut points = Vec::new();
    let mut skipped = 0;
    for &theta_deg in &theta {
        for &near_m in &near {
            for &period_s in &period {
                for &um in &u_min {
                    for &ug in &u_gamma {
                        for &rm in &r_min {
                            for &rg in &r_gamma {
                                let p = AsaParams {
                                    theta_deg,
                                    near_m,
                                    period_s,
                                    uwb: RateParams {
                                        min_hz: um,
                                        gamma_hz: ug,
                                        ..paper.uwb
                                    },
                                    radar: RateParams {
                                        min_hz: rm,
                                        gamma_hz: rg,
                                        ..paper.radar
                                    },
                                };
                                if p.validate().is_ok() {
                                    points.push(Setting::Asa(p));
                                } else {
                                    skipped += 1;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    Ok((points, skipped))
}

/// One run to do: a scenario variant and how to name it in errors.
pub(crate) struct Job {
    pub(crate) scenario: Scenario,
    pub(crate) what: String,
}

/// Scenario `base` with `setting` applied and the seed of run `seed_index`
/// ([`job_seed`] of the scenario name and the index).
pub(crate) fn variant(base: &Scenario, setting: Option<&Setting>, seed_index: u32) -> Scenario {
    let mut s = base.clone();
    if let Some(setting) = setting {
        setting.apply(&mut s);
    }
    s.seed = job_seed(&base.name, seed_index);
    s
}

/// Runs every job with `run` on a pool of `threads` threads (0: one per core); results in
/// job order, so they do not depend on the thread count. The first failure is the error.
pub(crate) fn run_jobs<T, F>(jobs: &[Job], threads: usize, run: &F) -> Result<Vec<T>, SweepError>
where
    T: Send,
    F: Fn(&Scenario) -> Result<T, String> + Sync,
{
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(batch::pool_threads(threads, jobs.len()))
        .build()
        .map_err(|e| SweepError::ThreadPool {
            threads,
            reason: e.to_string(),
        })?;
    pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                run(&job.scenario).map_err(|error| SweepError::Run {
                    what: job.what.clone(),
                    error,
                })
            })
            .collect()
    })
}

/// The runs of one setting over scenarios × seed indices, in the same order for every setting,
/// so that two settings' runs pair.
pub(crate) struct SettingRuns {
    /// Each run's primary RMSE, m, checked to be finite.
    pub(crate) rmse_m: Vec<f64>,
    /// Each run's summary.
    pub(crate) summaries: Vec<RunSummary>,
}

/// Runs every setting × scenario × seed index in `seeds` with `run` on `threads` threads
/// (0: one per core). A run is named in errors as "`label(i, setting)`, scenario … seed index
/// k (seed …)".
pub(crate) fn run_settings<F>(
    settings: &[Setting],
    scenarios: &[Scenario],
    seeds: std::ops::Range<u32>,
    threads: usize,
    run: &F,
    label: impl Fn(usize, &Setting) -> String,
) -> Result<Vec<SettingRuns>, SweepError>
where
    F: Fn(&Scenario) -> Result<RunSummary, String> + Sync,
{
    let mut jobs = Vec::new();
    for (i, setting) in settings.iter().enumerate() {
        let label = label(i, setting);
        for base in scenarios {
            for k in seeds.clone() {
                let scenario = variant(base, Some(setting), k);
                let what = format!(
                    "{label}, scenario {:?} seed index {k} (seed {})",
                    base.name, scenario.seed
                );
                jobs.push(Job { scenario, what });
            }
        }
    }
    let per = scenarios.len() * seeds.len();
    let summaries = run_jobs(&jobs, threads, run)?;
    group_runs(
        per,
        summaries
            .into_iter()
            .zip(jobs.into_iter().map(|j| j.what))
            .collect(),
    )
}

/// The store's record of a study: its kind, the file (absolute, so the merge finds it from any
/// folder), and its settings as text.
fn study_of(kind: StudyKind, file: &Path, settings: &[Setting]) -> Study {
    Study {
        kind,
        file: std::fs::canonicalize(file).unwrap_or_else(|_| file.to_path_buf()),
        settings: settings.iter().map(|s| format!("{s:?}")).collect(),
    }
}

/// The store's jobs of every setting × scenario × seed index `0 .. seeds`, with the seeds of
/// [`variant`]: they depend on the scenario name and the index only, not on the shard.
fn store_jobs(settings: &[Setting], scenarios: &[Scenario], seeds: u32) -> Vec<batch::Job> {
    let mut jobs = Vec::new();
    for (p, _) in (0_u32..).zip(settings) {
        for base in scenarios {
            for seed_index in 0..seeds {
                jobs.push(batch::Job {
                    setting: Some(p),
                    scenario_path: base.path.clone(),
                    scenario_name: base.name.clone(),
                    site: None,
                    seed_index,
                    seed: job_seed(&base.name, seed_index),
                });
            }
        }
    }
    jobs
}

/// Runs `opts.shard`'s part of every setting × scenario × seed with `run`, each finished job
/// saved in the job store of `opts.out_dir` ([`batch::run_study_shard`]).
fn run_settings_shard<F>(
    study: &Study,
    settings: &[Setting],
    scenarios: &[Scenario],
    seeds: u32,
    opts: &BatchOptions,
    progress: &dyn Progress,
    run: &F,
) -> Result<BatchReport, SweepError>
where
    F: Fn(&Scenario) -> Result<RunSummary, String> + Sync,
{
    let jobs = store_jobs(settings, scenarios, seeds);
    Ok(batch::run_study_shard(
        &jobs,
        study,
        opts,
        progress,
        |job| {
            let base = scenarios
                .iter()
                .find(|s| s.name == job.scenario_name)
                .ok_or_else(|| format!("scenario {:?} is not in the study", job.scenario_name))?;
            let setting = job
                .setting
                .and_then(|p| settings.get(p as usize))
                .ok_or_else(|| format!("{} has no setting of the study", job.id()))?;
            run(&variant(base, Some(setting), job.seed_index))
        },
    )?)
}

/// The runs of every setting from merged shards, as [`run_settings`] returns them; checks that
/// the merge is complete and that the study file read again plans the shards' jobs.
fn merged_settings(
    study: &Study,
    merged: &Merged,
    settings: &[Setting],
    scenarios: &[Scenario],
    seeds: u32,
) -> Result<Vec<SettingRuns>, SweepError> {
    let report = &merged.report;
    if let Some(first) = report.missing.first() {
        return Err(SweepError::Incomplete {
            out: report.out_dir.clone(),
            missing: report.missing.len(),
            first: first.clone(),
        });
    }
    let changed = |reason: String| SweepError::StudyChanged {
        file: study.file.clone(),
        reason,
    };
    let now = study_of(study.kind, &study.file, settings);
    if now.settings != study.settings {
        return Err(changed(format!(
            "its {} setting(s) differ from the shards' {}",
            now.settings.len(),
            study.settings.len()
        )));
    }
    let planned = store_jobs(settings, scenarios, seeds);
    if planned.len() != merged.jobs.len() {
        return Err(changed(format!(
            "it plans {} job(s) (settings × scenarios × seeds), the shards {}",
            planned.len(),
            merged.jobs.len()
        )));
    }
    let by_id: std::collections::BTreeMap<&JobId, &RunSummary> =
        merged.jobs.iter().map(|(id, s)| (id, s)).collect();
    let ordered = planned
        .iter()
        .map(|job| {
            let id = job.id();
            let summary = by_id
                .get(&id)
                .map(|s| (*s).clone())
                .ok_or_else(|| changed(format!("the shards do not plan its {id}")))?;
            Ok((summary, id.to_string()))
        })
        .collect::<Result<Vec<_>, SweepError>>()?;
    group_runs(scenarios.len() * seeds as usize, ordered)
}

/// Groups runs in setting × scenario × seed order, `per` runs per setting, with each run's
/// name for errors, into each setting's runs.
fn group_runs(per: usize, runs: Vec<(RunSummary, String)>) -> Result<Vec<SettingRuns>, SweepError> {
    let mut runs = runs.into_iter().peekable();
    let mut out = Vec::new();
    while runs.peek().is_some() {
        let (summaries, whats): (Vec<RunSummary>, Vec<String>) = runs.by_ref().take(per).unzip();
        let rmse_m = summaries
            .iter()
            .zip(&whats)
            .map(|(s, what)| primary_rmse(s, what))
            .collect::<Result<_, _>>()?;
        out.push(SettingRuns { rmse_m, summaries });
    }
    Ok(out)
}

/// Writes the outputs of merged shards of a sweep or characterization (a [`batch::merge`]
/// whose inputs hold a study) into `out`: reads the study file again, checks it plans the
/// shards' jobs, and writes exactly what the unsharded `feel sweep` writes. Returns the text
/// the unsharded run prints.
pub fn write_merged(study: &Study, merged: &Merged, out: &Path) -> Result<String, SweepError> {
    match study.kind {
        StudyKind::Sweep => {
            let spec = load_sweep(&study.file)?;
            let (settings, reference) = sweep_settings(&spec);
            let runs = merged_settings(study, merged, &settings, &spec.scenarios, spec.seeds)?;
            let report = sweep_report(&spec, reference, &runs)?;
            write_outputs(&spec, out, &report)?;
            Ok(report_text(&spec, &report))
        }
        StudyKind::Characterize => {
            let spec = load_characterize(&study.file)?;
            let settings = characterize::fig5_settings(&spec);
            let fixed = characterize::fixed(&settings);
            let runs = merged_settings(study, merged, &fixed, &spec.scenarios, spec.seeds)?;
            characterize::finish(&spec, &settings, runs, out).map(|c| c.text())
        }
    }
}

/// Runs `opts.shard`'s part of the sweep `spec` with `run` (`feel sweep FILE --shard I/N`):
/// each finished job saved in the job store of `opts.out_dir`, `opts.resume` continuing a
/// killed shard; `feel merge` then joins the shards and [`write_merged`] writes the outputs.
pub fn run_sweep_shard<F>(
    spec: &SweepSpec,
    opts: &BatchOptions,
    progress: &dyn Progress,
    run: F,
) -> Result<BatchReport, SweepError>
where
    F: Fn(&Scenario) -> Result<RunSummary, String> + Sync,
{
    let (settings, _) = sweep_settings(spec);
    let study = study_of(StudyKind::Sweep, &spec.path, &settings);
    run_settings_shard(
        &study,
        &settings,
        &spec.scenarios,
        spec.seeds,
        opts,
        progress,
        &run,
    )
}

/// Statistics of the paired differences `a[k] − b[k]` (the same scenario and seed in both);
/// `None` when there are none.
pub(crate) fn paired_change(a: &[f64], b: &[f64]) -> Option<Stats> {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    Stats::of(&d)
}

/// RMSE of the primary (first) estimator of a run, m, checked to be a finite number.
pub(crate) fn primary_rmse(summary: &RunSummary, what: &str) -> Result<f64, SweepError> {
    match summary.estimators.first() {
        Some(e) if e.rmse_m.is_finite() => Ok(e.rmse_m),
        Some(e) => Err(SweepError::Run {
            what: what.to_owned(),
            error: format!("the run's RMSE is {}", e.rmse_m),
        }),
        None => Err(SweepError::Run {
            what: what.to_owned(),
            error: "the run summary has no estimator".into(),
        }),
    }
}

/// A grid point's score.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// The setting.
    pub setting: Setting,
    /// RMSE of the primary estimator over scenarios × seeds, m.
    pub rmse: Stats,
    /// Change in RMSE against the same scenarios and seeds at the maximum rates (10 Hz,
    /// 130 Hz), m: paired, so its interval is that of the setting's effect.
    pub rmse_change: Stats,
    /// Mean sensing energy of a run, J.
    pub sensing_j: f64,
    /// Mean of the runs' mean sensing power, W.
    pub sensing_power_w: f64,
    /// Mean sensing saving against the same runs at maximum rates (0–1).
    pub sensing_saving: f64,
    /// Whether the point is on the Pareto front.
    pub pareto: bool,
}

impl PointResult {
    /// Upper 95 % bound of the mean RMSE, m: the maximum-rate runs' mean plus the upper bound
    /// of the paired change (= this point's mean plus the change's half-width); `None` with
    /// one run per point, which gives no interval.
    pub fn rmse_upper95_m(&self) -> Option<f64> {
        self.rmse_change
            .ci95_half_width
            .map(|half_width| self.rmse.mean + half_width)
    }
}

/// What a sweep found.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepReport {
    /// Every grid point, in grid order.
    pub points: Vec<PointResult>,
    /// Indices of the Pareto front, by increasing energy.
    pub front: Vec<usize>,
    /// Index of the recommended point: the lowest mean sensing energy whose upper 95 % bound
    /// of the RMSE ([`PointResult::rmse_upper95_m`]) is within the budget; `None` if no point
    /// meets it, or with one run per point (no bound).
    pub recommended: Option<usize>,
    /// Points the recommended one cannot be told apart from: within 5 % of its sensing
    /// energy, with a 95 % interval of the paired RMSE difference to it that holds 0.
    pub indistinct: Vec<usize>,
    /// The budget on the mean RMSE, m ([`AccuracyBudget::rmse_m`] of the maximum-rate
    /// runs' mean).
    pub budget_rmse_m: f64,
    /// The budget as the sweep file gave it.
    pub budget: AccuracyBudget,
}

impl SweepReport {
    /// The recommendation as text for the terminal: the setting as a ready RON block, or
    /// why there is none.
    pub fn recommendation(&self) -> String {
        let Some(i) = self.recommended else {
            let Some(best) = self
                .points
                .iter()
                .filter_map(PointResult::rmse_upper95_m)
                .reduce(f64::min)
            else {
                return "// One run per grid point gives no 95 % interval of the RMSE, so no \
                        point can be held to the budget: give the sweep `seeds: 2` or more.\n"
                    .to_string();
            };
            return format!(
                "// No grid point's upper 95 % bound of the mean RMSE meets the budget of \
                 {} (best: {:.2} cm): raise the budget, add seeds or widen the grid.\n",
                self.budget.describe(self.budget_rmse_m),
                best * 100.0
            );
        };
        let p = &self.points[i];
        let change = &p.rmse_change;
        let neighbours = if self.indistinct.is_empty() {
            "none".to_string()
        } else {
            self.indistinct
                .iter()
                .map(|&k| format!("{k} ({})", self.points[k].setting.summary()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        // A recommended point has a bound, hence a half-width.
        let half_width = change.ci95_half_width.unwrap_or(f64::NAN);
        format!(
            "// Recommended (point {i}): the cheapest whose upper 95 % bound of the mean RMSE \
             stays within the budget: {:.2} cm ≤ {} (mean {:.2} cm; paired against \
             the same {} runs at the maximum rates: {:+.2} ± {:.2} cm), at {:.2} J sensing \
             energy ({:.3} W, saving {:.1} % against maximum rates)\n\
             // Cannot be told apart from it (within 5 % of its energy, paired RMSE \
             difference's 95 % interval holds 0): {neighbours}\n{}",
            (p.rmse.mean + half_width) * 100.0,
            self.budget.describe(self.budget_rmse_m),
            p.rmse.mean * 100.0,
            change.n,
            change.mean * 100.0,
            half_width * 100.0,
            p.sensing_j,
            p.sensing_power_w,
            percent_to_tenths(p.sensing_saving),
            p.setting.ron_block()
        )
    }
}

/// Indices of the non-dominated points of `points` = (cost, error) pairs, both minimised:
/// no other point is at most as costly and at most as wrong and better in one of the two.
/// Points with a non-finite coordinate are never on the front. Sorted by (cost, error, index).
///
/// Method: sort by cost; walk groups of equal cost, keeping a group's lowest-error points if
/// their error is below every cheaper group's. O(n log n).
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
            .then(a.cmp(&b))
    });
    let mut front = Vec::new();
    let mut best_cheaper = f64::INFINITY;
    let mut k = 0;
    while k < order.len() {
        let cost = points[order[k]].0;
        let group_end = order[k..]
            .iter()
            .position(|&i| points[i].0 != cost)
            .map_or(order.len(), |n| k + n);
        let lowest = points[order[k]].1;
        if lowest < best_cheaper {
            front.extend(
                order[k..group_end]
                    .iter()
                    .filter(|&&i| points[i].1 == lowest),
            );
            best_cheaper = lowest;
        }
        k = group_end;
    }
    front
}

/// Index of the cheapest point of `points` = (cost, error) with error ≤ `budget`; ties go
/// to the lower error, then the lower index. `None` if no point meets the budget.
pub fn recommend(points: &[(f64, f64)], budget: f64) -> Option<usize> {
    (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1 <= budget)
        .min_by(|&a, &b| {
            points[a]
                .0
                .total_cmp(&points[b].0)
                .then(points[a].1.total_cmp(&points[b].1))
                .then(a.cmp(&b))
        })
}

/// Runs the sweep: every grid point × scenario × seed with `run` on `threads` threads
/// (0: one per core), then writes `points.csv`, `pareto.csv`, `pareto.png` and
/// `recommended.ron` into `out_dir` (created if missing).
pub fn run_sweep<F>(
    spec: &SweepSpec,
    out_dir: &Path,
    threads: usize,
    run: F,
) -> Result<SweepReport, SweepError>
where
    F: Fn(&Scenario) -> Result<RunSummary, String> + Sync,
{
    let (settings, reference_index) = sweep_settings(spec);
    let runs = run_settings(
        &settings,
        &spec.scenarios,
        0..spec.seeds,
        threads,
        &run,
        |p, setting| format!("grid point {p} ({})", setting.kind()),
    )?;
    let report = sweep_report(spec, reference_index, &runs)?;
    write_outputs(spec, out_dir, &report)?;
    Ok(report)
}

/// The settings a sweep runs: the grid, then the maximum rates unless the grid has them
/// (every point pairs with them); and the index of the maximum rates.
fn sweep_settings(spec: &SweepSpec) -> (Vec<Setting>, usize) {
    let reference = Setting::Fixed {
        uwb_hz: UWB_MAX_HZ,
        radar_hz: RADAR_MAX_HZ,
    };
    let mut settings: Vec<Setting> = spec.points.clone();
    let reference_index = settings
        .iter()
        .position(|s| *s == reference)
        .unwrap_or_else(|| {
            settings.push(reference);
            settings.len() - 1
        });
    (settings, reference_index)
}

/// The sweep's scores, front and recommendation from the runs of [`sweep_settings`].
fn sweep_report(
    spec: &SweepSpec,
    reference_index: usize,
    runs: &[SettingRuns],
) -> Result<SweepReport, SweepError> {
    let paired = |a: usize, b: usize| paired_change(&runs[a].rmse_m, &runs[b].rmse_m);
    let no_runs = |p: usize| SweepError::Run {
        what: format!("grid point {p}"),
        error: "no runs".into(),
    };
    let mut points = Vec::with_capacity(spec.points.len());
    for (p, setting) in spec.points.iter().enumerate() {
        let summaries = &runs[p].summaries;
        let mean = |f: fn(&RunSummary) -> f64| {
            summaries.iter().map(f).sum::<f64>() / summaries.len() as f64
        };
        points.push(PointResult {
            setting: *setting,
            rmse: Stats::of(&runs[p].rmse_m).ok_or_else(|| no_runs(p))?,
            rmse_change: paired(p, reference_index).ok_or_else(|| no_runs(p))?,
            sensing_j: mean(|s| s.energy.sensing_j),
            sensing_power_w: mean(|s| s.energy.mean_sensing_power_w),
            sensing_saving: mean(|s| s.energy.sensing_saving),
            pareto: false,
        });
    }
    let scores: Vec<(f64, f64)> = points.iter().map(|p| (p.sensing_j, p.rmse.mean)).collect();
    let front = pareto_front(&scores);
    for &i in &front {
        points[i].pareto = true;
    }
    let bounds: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.sensing_j, p.rmse_upper95_m().unwrap_or(f64::INFINITY)))
        .collect();
    let max_rates =
        Stats::of(&runs[reference_index].rmse_m).ok_or_else(|| no_runs(reference_index))?;
    let budget_rmse_m = spec.budget.rmse_m(max_rates.mean);
    let recommended = recommend(&bounds, budget_rmse_m);
    let indistinct = recommended.map_or_else(Vec::new, |r| {
        (0..points.len())
            .filter(|&k| {
                k != r
                    && (points[k].sensing_j - points[r].sensing_j).abs()
                        <= 0.05 * points[r].sensing_j
                    && paired(k, r).is_some_and(|d| {
                        d.ci95_half_width
                            .is_some_and(|h| d.mean - h <= 0.0 && d.mean + h >= 0.0)
                    })
            })
            .collect()
    });
    Ok(SweepReport {
        recommended,
        indistinct,
        points,
        front,
        budget_rmse_m,
        budget: spec.budget,
    })
}

/// Creates `dir` and writes `name` into it.
pub(crate) fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, SweepError> {
    std::fs::create_dir_all(dir).map_err(|source| SweepError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let path = dir.join(name);
    std::fs::write(&path, bytes).map_err(|source| SweepError::Write {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

/// Header of `points.csv` and `pareto.csv`.
const POINTS_HEADER: &str = "point,kind,theta_deg,near_m,period_s,uwb_min_hz,uwb_gamma_hz,uwb_max_hz,radar_min_hz,radar_gamma_hz,radar_max_hz,uwb_hz,radar_hz,runs,rmse_mean_m,rmse_ci95_m,rmse_change_mean_m,rmse_change_ci95_m,rmse_upper95_m,sensing_j_mean,sensing_power_w_mean,sensing_saving_mean,pareto,recommended";

fn point_row(i: usize, p: &PointResult, recommended: bool) -> String {
    let opt = |v: Option<f64>| v.map_or_else(String::new, |v| v.to_string());
    let params = match p.setting {
        Setting::Asa(a) => format!(
            "{},{},{},{},{},{},{},{},{},,",
            a.theta_deg,
            a.near_m,
            a.period_s,
            a.uwb.min_hz,
            a.uwb.gamma_hz,
            a.uwb.max_hz,
            a.radar.min_hz,
            a.radar.gamma_hz,
            a.radar.max_hz
        ),
        Setting::Fixed { uwb_hz, radar_hz } => format!(",,,,,,,,,{uwb_hz},{radar_hz}"),
    };
    format!(
        "{i},{},{params},{},{},{},{},{},{},{},{},{},{},{}\n",
        p.setting.kind(),
        p.rmse.n,
        p.rmse.mean,
        opt(p.rmse.ci95_half_width),
        p.rmse_change.mean,
        opt(p.rmse_change.ci95_half_width),
        opt(p.rmse_upper95_m()),
        p.sensing_j,
        p.sensing_power_w,
        p.sensing_saving,
        p.pareto,
        recommended
    )
}

fn write_outputs(spec: &SweepSpec, dir: &Path, report: &SweepReport) -> Result<(), SweepError> {
    let rec = |i: usize| report.recommended == Some(i);
    let mut all = format!("{POINTS_HEADER}\n");
    for (i, p) in report.points.iter().enumerate() {
        all.push_str(&point_row(i, p, rec(i)));
    }
    write_file(dir, "points.csv", all.as_bytes())?;
    let mut front = format!("{POINTS_HEADER}\n");
    for &i in &report.front {
        front.push_str(&point_row(i, &report.points[i], rec(i)));
    }
    write_file(dir, "pareto.csv", front.as_bytes())?;
    write_file(dir, "recommended.ron", report.recommendation().as_bytes())?;

    let cm = |p: &PointResult| (p.sensing_j, p.rmse.mean * 100.0);
    let hw = |p: &PointResult| p.rmse_change.ci95_half_width.unwrap_or(0.0) * 100.0;
    let mut series = vec![
        Series {
            label: format!(
                "grid points ({}), bars: 95 % interval paired vs maximum rates",
                report.points.len()
            ),
            points: report.points.iter().map(cm).collect(),
            color: 6,
            mark: Mark::Points,
            y_err: report.points.iter().map(hw).collect(),
        },
        Series {
            label: "Pareto front".into(),
            points: report
                .front
                .iter()
                .map(|&i| cm(&report.points[i]))
                .collect(),
            color: 0,
            mark: Mark::LinePoints,
            y_err: Vec::new(),
        },
    ];
    if let Some(i) = report.recommended {
        series.push(Series {
            label: "recommended".into(),
            points: vec![cm(&report.points[i])],
            color: 3,
            mark: Mark::Points,
            y_err: vec![hw(&report.points[i])],
        });
    }
    let panel = Panel {
        title: format!(
            "{}: {} × {} seed(s) per point",
            scenario_names(&spec.scenarios),
            spec.scenarios.len(),
            spec.seeds
        ),
        x_label: "mean sensing energy per run (J)".into(),
        y_label: "mean RMSE, primary estimator (cm)".into(),
        series,
        hlines: vec![Guide {
            label: match spec.budget {
                AccuracyBudget::Rmse(_) => format!("budget {:.1} cm", report.budget_rmse_m * 100.0),
                AccuracyBudget::AboveMaxRates(margin_m) => format!(
                    "budget {:.1} cm: maximum rates + {:.1} cm",
                    report.budget_rmse_m * 100.0,
                    margin_m * 100.0
                ),
            },
            at: report.budget_rmse_m * 100.0,
            color: plot::color(3),
            dashed: false,
        }],
        ..Panel::default()
    };
    plot::panels_png(
        &dir.join("pareto.png"),
        &format!(
            "Sweep {:?}: sensing energy vs localization error",
            spec.name
        ),
        1,
        &[panel],
        (1000, 700),
    )?;
    Ok(())
}

/// The sweep as text: what it ran and the recommendation.
pub fn report_text(spec: &SweepSpec, report: &SweepReport) -> String {
    let mut out = spec.grid_text();
    let _ = writeln!(out, "; Pareto front {} point(s)", report.front.len());
    out.push_str(&report.recommendation());
    out
}

impl SweepSpec {
    /// "sweep NAME: N grid point(s) (K combination(s) ... left out) × S scenario(s) × R
    /// seed(s)", without a line end.
    fn grid_text(&self) -> String {
        format!(
            "sweep {:?}: {} grid point(s){} × {} scenario(s) × {} seed(s)",
            self.name,
            self.points.len(),
            if self.skipped > 0 {
                format!(" ({} combination(s) with f_min ≥ γ left out)", self.skipped)
            } else {
                String::new()
            },
            self.scenarios.len(),
            self.seeds,
        )
    }
}

/// The names of `scenarios`, comma-separated (for titles and summaries).
pub(crate) fn scenario_names(scenarios: &[Scenario]) -> String {
    scenarios
        .iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// `feel check` of a study file: `Some` with what a `Sweep(...)` or `Characterize(...)` file
/// holds, loaded and checked as `feel sweep` would load it (or its error), `None` for any
/// other file (a world or scenario, for [`crate::check_file`]).
pub fn check_study_file(path: &Path) -> Option<Result<String, SweepError>> {
    let kind = read_text(path)
        .ok()
        .and_then(|text| crate::error::first_identifier(&text))?;
    let hz = |rates: &[f64]| {
        rates
            .iter()
            .map(f64::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    };
    match kind.as_str() {
        "Sweep" => Some(load_sweep(path).map(|spec| {
            let runs = sweep_settings(&spec).0.len() * spec.scenarios.len() * spec.seeds as usize;
            format!(
                "{}: {runs} runs, the maximum rates included (every point is paired against \
                 them)\n  \
                 scenarios: {}\n  budget: {}",
                spec.grid_text(),
                scenario_names(&spec.scenarios),
                spec.budget.stated()
            )
        })),
        "Characterize" => Some(load_characterize(path).map(|spec| {
            format!(
                "characterization {:?}: {} scenario(s) × {} seed(s) per rate\n  \
                 scenarios: {} (γ from {:?}'s RMSE)\n  UWB: {} Hz, the radar at {RADAR_MAX_HZ} Hz\n  \
                 radar: {} Hz, UWB at {UWB_MAX_HZ} Hz\n  tolerance: {:.2} cm above the maximum rate",
                spec.name,
                spec.scenarios.len(),
                spec.seeds,
                scenario_names(&spec.scenarios),
                spec.scenarios[0].estimators[0],
                hz(&spec.uwb_hz),
                hz(&spec.radar_hz),
                spec.tolerance_m * 100.0
            )
        })),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::field_line;

    /// A sweep's fields are found by the loaders' one line finder.
    #[test]
    fn field_line_finds_nested_keys_outside_comments() {
        let text = "Sweep(\n  // radar: (gamma_hz: [1.0])\n  asa: (\n    uwb: (gamma_hz: [7.0]),\n    radar: (\n      gamma_hz: [16.0, 500.0],\n    ),\n  ),\n)\n";
        assert_eq!(field_line(text, "asa.radar.gamma_hz[1]"), Some(6));
        assert_eq!(field_line(text, "asa.uwb.gamma_hz[0]"), Some(4));
        assert_eq!(field_line(text, "budget.rmse_m"), None);
    }

    #[test]
    fn fixed_setting_block_is_scenario_ron() {
        let block = Setting::Fixed {
            uwb_hz: 7.0,
            radar_hz: 16.0,
        }
        .ron_block();
        assert_eq!(
            block,
            "asa: None,\nsensors: (uwb: (rate_hz: 7.0), radar: (rate_hz: 16.0)),\n"
        );
    }
}
