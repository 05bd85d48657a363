//! The paper's Fig. 5 (§IV-B "Trade off between localization error and sensing power"):
//! RMSE and sensing power against the UWB rate f_u (radar at its maximum) and the radar
//! rate f_r (UWB at its maximum), at fixed rates, and the threshold rates γ_u and γ_r by the
//! paper's definition (§III-C): the lowest rate whose RMSE is within 1 cm of the RMSE at the
//! maximum rate.
//!
//! Reading of "within 1 cm" on a measured, slightly noisy curve: γ is the lowest rate f of
//! the list such that *every* listed rate ≥ f is within the tolerance (a lucky dip at a low
//! rate does not count); on a monotone curve this is the literal definition.
//!
//! Every rate's runs use the same seeds as the maximum-rate runs, so each rate also gets the
//! paired change in RMSE against them with its 95 % confidence interval; where that interval
//! is wider than the tolerance, the seeds do not resolve γ and a note says how many would.
//!
//! Output directory `DIR`: `characterize.csv`, `fig5.png`, `asa.ron` (the ready `asa:` block).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use feel_fusion::{AsaParams, EstimatorKind, RateParams};
use serde::Deserialize;

use super::{
    Checker, Setting, SettingRuns, SweepError, asa_ron, paired_change, refuse_kind, run_settings,
    run_settings_shard, study_of, write_file,
};
use crate::error::{parse_ron, read_text};
use crate::run::summary::RunSummary;
use crate::scenario::spec::EstimatorSpec;
use crate::scenario::{MIN_RATE_HZ, RADAR_MAX_HZ, Scenario, UWB_MAX_HZ};
use crate::study::batch::stats::Stats;
use crate::study::batch::{BatchOptions, BatchReport, Progress, StudyKind, check_job_count};
use crate::study::plot::{self, Guide, Mark, Panel, Series};

/// UWB rates of the paper's Fig. 5, Hz: 1 to 10 Hz in 1 Hz steps (§III-C: f_u ∈ [1, 10] Hz).
pub const PAPER_UWB_HZ: [f64; 10] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0];

/// Radar rates of the paper's Fig. 5, Hz: 1 to 130 Hz, roughly log-spaced (steps of 1.3–2×)
/// and through the paper's γ_r = 16 Hz and f_r(max) = 130 Hz (§III-C, §IV-B).
pub const PAPER_RADAR_HZ: [f64; 14] = [
    1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0, 96.0, 130.0,
];

/// The paper's tolerance of the threshold rates, m (§III-C: "negligible reduction in
/// accuracy (< 1 cm)").
pub const PAPER_TOLERANCE_M: f64 = 0.01;

/// A validated characterization.
#[derive(Clone, Debug, PartialEq)]
pub struct CharacterizeSpec {
    /// Name (default: the file name).
    pub name: String,
    /// Scenarios every rate runs (the paper: E2, race track).
    pub scenarios: Vec<Scenario>,
    /// Runs per scenario and rate, ≥ 1.
    pub seeds: u32,
    /// Until-resolved mode: while a rate's 95 % interval of the paired RMSE change is wider
    /// than the tolerance, the seeds double, up to this many (`seeds` or fewer: a single
    /// round).
    pub max_seeds: u32,
    /// UWB rates, Hz, ascending, without repeats, ending at [`UWB_MAX_HZ`] (the reference of
    /// γ_u); radar at [`RADAR_MAX_HZ`].
    pub uwb_hz: Vec<f64>,
    /// Radar rates, Hz, ascending, without repeats, ending at [`RADAR_MAX_HZ`] (the reference
    /// of γ_r); UWB at [`UWB_MAX_HZ`].
    pub radar_hz: Vec<f64>,
    /// Largest RMSE increase over the reference still counted as negligible, m.
    pub tolerance_m: f64,
}

impl CharacterizeSpec {
    /// The paper's characterization of `scenarios` with `seeds` runs per rate:
    /// [`PAPER_UWB_HZ`], [`PAPER_RADAR_HZ`], [`PAPER_TOLERANCE_M`].
    pub fn paper(name: &str, scenarios: Vec<Scenario>, seeds: u32) -> Self {
        Self {
            name: name.to_owned(),
            scenarios,
            seeds,
            max_seeds: seeds,
            uwb_hz: PAPER_UWB_HZ.to_vec(),
            radar_hz: PAPER_RADAR_HZ.to_vec(),
            tolerance_m: PAPER_TOLERANCE_M,
        }
    }
}

/// `Characterize(...)` as written.
#[derive(Debug, Deserialize)]
#[serde(rename = "Characterize", deny_unknown_fields)]
struct CharacterizeFile {
    #[serde(default)]
    name: Option<String>,
    scenarios: Vec<String>,
    #[serde(default = "default_seeds")]
    seeds: u32,
    #[serde(default = "default_uwb")]
    uwb_hz: Vec<f64>,
    #[serde(default = "default_radar")]
    radar_hz: Vec<f64>,
    #[serde(default = "default_tolerance")]
    tolerance_m: f64,
    #[serde(default)]
    primary: Option<EstimatorSpec>,
}

fn default_seeds() -> u32 {
    3
}
fn default_uwb() -> Vec<f64> {
    PAPER_UWB_HZ.to_vec()
}
fn default_radar() -> Vec<f64> {
    PAPER_RADAR_HZ.to_vec()
}
fn default_tolerance() -> f64 {
    PAPER_TOLERANCE_M
}

/// Loads and validates a `Characterize(...)` file and its scenarios.
pub fn load_characterize(path: &Path) -> Result<CharacterizeSpec, SweepError> {
    let text = read_text(path).map_err(|e| SweepError::File(Box::new(e)))?;
    refuse_kind(
        path,
        &text,
        ("Sweep", "a sweep file"),
        "allowed with --characterize: a `Characterize(...)` file; run a `Sweep(...)` file \
         with `feel sweep FILE`",
    )?;
    let file: CharacterizeFile =
        parse_ron(path, &text).map_err(|e| SweepError::File(Box::new(e)))?;
    let check = Checker { path, text: &text };
    let mut scenarios = check.scenarios(&file.scenarios)?;
    if let Some(primary) = file.primary.map(EstimatorKind::from) {
        // γ is derived from the first estimator's RMSE: put the chosen one first.
        for s in &mut scenarios {
            s.estimators.retain(|&k| k != primary);
            s.estimators.insert(0, primary);
        }
    }
    let seeds = check.seeds(file.seeds)?;
    let sorted = |field: &str, v: &[f64], max: f64, unit: &str| -> Result<Vec<f64>, SweepError> {
        let mut v = check.rates(field, v, (MIN_RATE_HZ, max), unit)?;
        v.sort_by(f64::total_cmp);
        v.dedup();
        if v.len() < 2 || v.last() != Some(&max) {
            return Err(check.invalid(
                field,
                format!("{v:?}"),
                &format!(
                    "allowed: at least two different rates, the largest {max} Hz (the maximum \
                     rate: the reference of γ, paper §III-C)"
                ),
            ));
        }
        Ok(v)
    };
    let uwb_hz = sorted("uwb_hz", &file.uwb_hz, UWB_MAX_HZ, "Hz (DWM1001)")?;
    let radar_hz = sorted("radar_hz", &file.radar_hz, RADAR_MAX_HZ, "Hz (AWR1843)")?;
    if !(file.tolerance_m.is_finite() && file.tolerance_m > 0.0) {
        return Err(check.invalid("tolerance_m", file.tolerance_m, "allowed: a number > 0, m"));
    }
    let spec = CharacterizeSpec {
        name: file
            .name
            .unwrap_or_else(|| crate::site::world::file_stem(path)),
        scenarios,
        seeds,
        max_seeds: seeds,
        uwb_hz,
        radar_hz,
        tolerance_m: file.tolerance_m,
    };
    spec.check_runs(seeds)?;
    Ok(spec)
}

impl CharacterizeSpec {
    /// Refuses a characterization of more than [`MAX_JOBS`](crate::study::batch::MAX_JOBS)
    /// runs at `seeds` seeds.
    fn check_runs(&self, seeds: u32) -> Result<(), SweepError> {
        let runs = fig5_settings(self).len() as u64 * self.scenarios.len() as u64;
        check_job_count(runs * u64::from(seeds), "settings × scenarios × seeds")?;
        Ok(())
    }
}

/// One rate of a curve.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvePoint {
    /// The swept sensor's rate, Hz.
    pub rate_hz: f64,
    /// RMSE of the primary estimator over scenarios × seeds, m.
    pub rmse: Stats,
    /// Change in RMSE against the maximum-rate run of the same scenario and seed, over
    /// scenarios × seeds, m (positive: worse than at the maximum rates).
    pub rmse_change: Stats,
    /// Mean of the runs' mean sensing power, W.
    pub sensing_power_w: f64,
}

/// The characterization's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Characterization {
    /// RMSE and power against f_u (radar at its maximum), ascending rate.
    pub uwb: Vec<CurvePoint>,
    /// RMSE and power against f_r (UWB at its maximum), ascending rate.
    pub radar: Vec<CurvePoint>,
    /// γ_u, Hz.
    pub gamma_u_hz: f64,
    /// γ_r, Hz.
    pub gamma_r_hz: f64,
    /// The tolerance used, m.
    pub tolerance_m: f64,
    /// Sensing-power saving of (γ_u, γ_r) against (f_u max, f_r max), 0–1. Sensing power is
    /// a sum over the sensors, so P(γ_u, γ_r) = P(γ_u, f_r max) + P(f_u max, γ_r) −
    /// P(f_u max, f_r max), all three measured on the curves.
    pub saving: f64,
    /// The setting to paste: the paper's θ', d', T and f_min (5 Hz, 4 Hz) where below γ,
    /// else the next lower measured rate; γ as found; f_max the curves' largest rates.
    pub asa: AsaParams,
    /// Remarks on the derivation (for example γ at the maximum rate: nothing to save).
    pub notes: Vec<String>,
}

/// γ by the paper's definition on `curve` = (rate Hz, RMSE m) sorted by ascending rate: the
/// lowest rate from which on every RMSE is below the RMSE at the largest rate plus
/// `tolerance`. `None` for an empty curve.
pub fn threshold_rate(curve: &[(f64, f64)], tolerance: f64) -> Option<f64> {
    let &(_, reference) = curve.last()?;
    let mut gamma = None;
    for &(rate, rmse) in curve.iter().rev() {
        if rmse - reference < tolerance {
            gamma = Some(rate);
        } else {
            break;
        }
    }
    gamma
}

/// Runs the characterization with `run` on `threads` threads (0: one per core) and writes
/// `characterize.csv`, `fig5.png` and `asa.ron` into `out_dir`.
pub fn characterize<F>(
    spec: &CharacterizeSpec,
    out_dir: &Path,
    threads: usize,
    run: F,
) -> Result<Characterization, SweepError>
where
    F: Fn(&Scenario) -> Result<RunSummary, String> + Sync,
{
    let settings = fig5_settings(spec);
    spec.check_runs(spec.max_seeds)?;
    // Per setting, every run's figures, in the same (scenario, seed index) order for every
    // setting, so that they pair.
    let mut runs: Vec<Vec<RunFigures>> = vec![Vec::new(); settings.len()];
    let (mut done, mut seeds) = (0, spec.seeds);
    loop {
        let round = run_settings(
            &fixed(&settings),
            &spec.scenarios,
            done..seeds,
            threads,
            &run,
            |k, _| {
                let (uwb_hz, radar_hz) = settings[k];
                format!("characterization at f_u {uwb_hz} Hz, f_r {radar_hz} Hz")
            },
        )?;
        append_figures(&mut runs, round);
        let mut result = scored(spec, &settings, &runs)?;
        let widest = widest_open_rate(&result).map_or(0.0, |(_, _, h)| h);
        if widest == 0.0 || seeds >= spec.max_seeds {
            if spec.max_seeds > spec.seeds {
                result.notes.push(if widest == 0.0 {
                    format!(
                        "resolved with {seeds} seed(s) per scenario and rate: every rate's 95 % \
                         interval of the RMSE change lies below or above the {:.1} cm tolerance",
                        spec.tolerance_m * 100.0
                    )
                } else {
                    format!(
                        "not resolved at the cap of {seeds} seed(s) per scenario and rate \
                         (widest interval ±{:.1} cm)",
                        widest * 100.0
                    )
                });
            }
            write_outputs(spec, out_dir, &result)?;
            return Ok(result);
        }
        done = seeds;
        seeds = (2 * seeds).min(spec.max_seeds);
    }
}

/// Whether `p`'s 95 % interval of the paired RMSE change holds the tolerance: the seeds cannot
/// tell whether the rate is within it or not. A rate whose whole interval lies below the
/// tolerance (negligible loss) or above it (a real loss) is resolved, however wide.
fn straddles(p: &CurvePoint, tolerance_m: f64) -> bool {
    p.rmse_change.ci95_half_width.is_some_and(|h| {
        let m = p.rmse_change.mean;
        m - h < tolerance_m && m + h > tolerance_m
    })
}

/// The rate of `curve` with the widest 95 % interval of the paired RMSE change among those
/// whose interval holds the tolerance (the last of equals); `None` when none does.
fn widest_open(curve: &[CurvePoint], tolerance_m: f64) -> Option<&CurvePoint> {
    let half_width = |p: &CurvePoint| p.rmse_change.ci95_half_width.unwrap_or(0.0);
    curve
        .iter()
        .filter(|p| straddles(p, tolerance_m))
        .max_by(|a, b| half_width(a).total_cmp(&half_width(b)))
}

/// The sensor and rate of the widest open interval over both curves (radar on a tie), and its
/// half-width, m; `None` when γ is resolved.
fn widest_open_rate(c: &Characterization) -> Option<(&'static str, &CurvePoint, f64)> {
    let open = |sensor: &'static str, curve| {
        let p: &CurvePoint = widest_open(curve, c.tolerance_m)?;
        Some((sensor, p, p.rmse_change.ci95_half_width?))
    };
    let uwb = open("UWB", &c.uwb);
    let radar = open("radar", &c.radar);
    match (uwb, radar) {
        (Some(u), Some(r)) => Some(if r.2 >= u.2 { r } else { u }),
        (u, r) => u.or(r),
    }
}

/// What the characterization keeps of one run.
#[derive(Clone, Copy, Debug)]
struct RunFigures {
    /// The primary estimator's RMSE, m.
    rmse_m: f64,
    /// Its largest error, m.
    max_error_m: f64,
    /// Mean sensing power, W.
    power_w: f64,
}

/// A run whose primary estimate strays this far, m, has followed fixes far off (a room is a
/// few metres across; on track the estimators stay within decimetres).
const EXCURSION_M: f64 = 1.0;

/// The distinct settings of a characterization (UWB, radar Hz): the f_u curve at f_r max,
/// the f_r curve at f_u max; (max, max) once.
pub(super) fn fig5_settings(spec: &CharacterizeSpec) -> Vec<(f64, f64)> {
    let mut settings: Vec<(f64, f64)> = spec.uwb_hz.iter().map(|&u| (u, RADAR_MAX_HZ)).collect();
    for &r in &spec.radar_hz {
        if !settings.contains(&(UWB_MAX_HZ, r)) {
            settings.push((UWB_MAX_HZ, r));
        }
    }
    settings
}

/// The (UWB, radar Hz) pairs as fixed-rate settings.
pub(super) fn fixed(settings: &[(f64, f64)]) -> Vec<Setting> {
    settings
        .iter()
        .map(|&(uwb_hz, radar_hz)| Setting::Fixed { uwb_hz, radar_hz })
        .collect()
}

/// Appends each run's figures of a round to its setting's list.
fn append_figures(runs: &mut [Vec<RunFigures>], round: Vec<SettingRuns>) {
    for (figures, setting) in runs.iter_mut().zip(round) {
        figures.extend(
            setting
                .rmse_m
                .iter()
                .zip(&setting.summaries)
                .map(|(&rmse_m, s)| RunFigures {
                    rmse_m,
                    max_error_m: s.estimators.first().map_or(0.0, |e| e.max_error_m),
                    power_w: s.energy.mean_sensing_power_w,
                }),
        );
    }
}

/// [`score`] of the runs so far, with the note on what drives the spread.
fn scored(
    spec: &CharacterizeSpec,
    settings: &[(f64, f64)],
    runs: &[Vec<RunFigures>],
) -> Result<Characterization, SweepError> {
    let mut result = score(spec, settings, runs)?;
    result.notes.extend(spread_note(settings, runs, &result));
    Ok(result)
}

/// The characterization of merged shards' runs (one round of `spec.seeds`), written into
/// `out_dir` as [`characterize`] writes it.
pub(super) fn finish(
    spec: &CharacterizeSpec,
    settings: &[(f64, f64)],
    round: Vec<SettingRuns>,
    out_dir: &Path,
) -> Result<Characterization, SweepError> {
    let mut runs: Vec<Vec<RunFigures>> = vec![Vec::new(); settings.len()];
    append_figures(&mut runs, round);
    let result = scored(spec, settings, &runs)?;
    write_outputs(spec, out_dir, &result)?;
    Ok(result)
}

/// Runs `opts.shard`'s part of the characterization in `file` (`feel sweep --characterize
/// FILE --shard I/N`): every rate × scenario × seed index `0 .. spec.seeds`, each finished
/// job saved in the job store of `opts.out_dir`, `opts.resume` continuing a killed shard.
/// One round only: the doubling of `--until-resolved` depends on the results so far.
pub fn characterize_shard<F>(
    spec: &CharacterizeSpec,
    file: &Path,
    opts: &BatchOptions,
    progress: &dyn Progress,
    run: F,
) -> Result<BatchReport, SweepError>
where
    F: Fn(&Scenario) -> Result<RunSummary, String> + Sync,
{
    let settings = fixed(&fig5_settings(spec));
    let study = study_of(StudyKind::Characterize, file, &settings);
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

/// The index of the maximum-rate setting (the lists end at the maxima, checked on loading).
fn reference_index(settings: &[(f64, f64)]) -> Result<usize, SweepError> {
    settings
        .iter()
        .position(|&s| s == (UWB_MAX_HZ, RADAR_MAX_HZ))
        .ok_or_else(|| SweepError::Run {
            what: "characterization at the maximum rates".into(),
            error: "no runs".into(),
        })
}

/// What drives the spread where γ is not resolved, measured: at the rate with the widest
/// interval that holds the tolerance, the pairs in which either run's estimate strayed more
/// than [`EXCURSION_M`], and their share of Σ(change²).
fn spread_note(
    settings: &[(f64, f64)],
    runs: &[Vec<RunFigures>],
    c: &Characterization,
) -> Option<String> {
    let (sensor, p, _) = widest_open_rate(c)?;
    let setting = if sensor == "UWB" {
        (p.rate_hz, RADAR_MAX_HZ)
    } else {
        (UWB_MAX_HZ, p.rate_hz)
    };
    let k = settings.iter().position(|&s| s == setting)?;
    let reference = &runs[reference_index(settings).ok()?];
    let (mut strayed, mut strayed_sq, mut total_sq) = (0, 0.0, 0.0);
    for (a, b) in runs[k].iter().zip(reference) {
        let sq = (a.rmse_m - b.rmse_m).powi(2);
        total_sq += sq;
        if a.max_error_m.max(b.max_error_m) > EXCURSION_M {
            strayed += 1;
            strayed_sq += sq;
        }
    }
    (total_sq > 0.0).then(|| {
        format!(
            "what drives the spread at {sensor} {} Hz: in {strayed} of {} pairs of runs the \
             estimate strayed more than {EXCURSION_M} m (at this rate or at the maximum), and \
             those pairs carry {:.0} % of Σ(RMSE change)²",
            p.rate_hz,
            runs[k].len(),
            100.0 * strayed_sq / total_sq
        )
    })
}

/// The curves, γ and the ASA setting from the runs so far.
fn score(
    spec: &CharacterizeSpec,
    settings: &[(f64, f64)],
    runs: &[Vec<RunFigures>],
) -> Result<Characterization, SweepError> {
    let rmse_of = |k: usize| runs[k].iter().map(|r| r.rmse_m).collect::<Vec<f64>>();
    let reference = rmse_of(reference_index(settings)?);
    let mut scored = Vec::with_capacity(settings.len());
    for (k, setting) in settings.iter().enumerate() {
        let power = runs[k].iter().map(|r| r.power_w).sum::<f64>() / runs[k].len().max(1) as f64;
        let rmses = rmse_of(k);
        let (Some(rmse), Some(rmse_change)) =
            (Stats::of(&rmses), paired_change(&rmses, &reference))
        else {
            return Err(SweepError::Run {
                what: format!("characterization at {setting:?}"),
                error: "no runs".into(),
            });
        };
        scored.push((*setting, rmse, rmse_change, power));
    }
    let curve = |pick: &dyn Fn(&(f64, f64)) -> Option<f64>| -> Vec<CurvePoint> {
        scored
            .iter()
            .filter_map(|(s, rmse, rmse_change, p)| {
                pick(s).map(|rate_hz| CurvePoint {
                    rate_hz,
                    rmse: *rmse,
                    rmse_change: *rmse_change,
                    sensing_power_w: *p,
                })
            })
            .collect()
    };
    let mut uwb = curve(&|&(u, r)| (r == RADAR_MAX_HZ && spec.uwb_hz.contains(&u)).then_some(u));
    let mut radar = curve(&|&(u, r)| (u == UWB_MAX_HZ && spec.radar_hz.contains(&r)).then_some(r));
    uwb.sort_by(|a, b| a.rate_hz.total_cmp(&b.rate_hz));
    radar.sort_by(|a, b| a.rate_hz.total_cmp(&b.rate_hz));
    Ok(derive(uwb, radar, spec.tolerance_m))
}

/// γ, saving and the ASA setting from the two measured curves.
fn derive(uwb: Vec<CurvePoint>, radar: Vec<CurvePoint>, tolerance_m: f64) -> Characterization {
    let (u_max, r_max) = (UWB_MAX_HZ, RADAR_MAX_HZ);
    let pairs = |c: &[CurvePoint]| {
        c.iter()
            .map(|p| (p.rate_hz, p.rmse.mean))
            .collect::<Vec<_>>()
    };
    let gamma_u_hz = threshold_rate(&pairs(&uwb), tolerance_m).unwrap_or(u_max);
    let gamma_r_hz = threshold_rate(&pairs(&radar), tolerance_m).unwrap_or(r_max);
    let power_at = |c: &[CurvePoint], rate: f64| {
        c.iter()
            .find(|p| p.rate_hz == rate)
            .map_or(f64::NAN, |p| p.sensing_power_w)
    };
    let p_max = power_at(&uwb, u_max);
    let p_gamma = power_at(&uwb, gamma_u_hz) + power_at(&radar, gamma_r_hz) - p_max;
    let paper = AsaParams::default();
    let mut notes = Vec::new();
    let uwb_rates = rate_params(&uwb, gamma_u_hz, paper.uwb, "UWB", &mut notes);
    let radar_rates = rate_params(&radar, gamma_r_hz, paper.radar, "radar", &mut notes);
    notes.extend(resolution_note(&uwb, tolerance_m, "UWB"));
    notes.extend(resolution_note(&radar, tolerance_m, "radar"));
    Characterization {
        uwb,
        radar,
        gamma_u_hz,
        gamma_r_hz,
        tolerance_m,
        saving: 1.0 - p_gamma / p_max,
        asa: AsaParams {
            uwb: uwb_rates,
            radar: radar_rates,
            ..paper
        },
        notes,
    }
}

/// A note when a rate's 95 % interval of `curve`'s paired RMSE change holds `tolerance_m`
/// (see [`straddles`]): γ then rests on noise. Named: the widest such interval. The
/// half-width h falls as 1/√n, so an interval about a mean change m leaves the tolerance t
/// behind after about n·(h/|t − m|)² runs per rate; the note gives the most that any open
/// interval needs.
fn resolution_note(curve: &[CurvePoint], tolerance_m: f64, sensor: &str) -> Option<String> {
    let p = widest_open(curve, tolerance_m)?;
    let (rate_hz, n, half_width) = (p.rate_hz, p.rmse_change.n, p.rmse_change.ci95_half_width?);
    let needed = curve
        .iter()
        .filter(|q| straddles(q, tolerance_m))
        .filter_map(|q| {
            let h = q.rmse_change.ci95_half_width?;
            let margin = (tolerance_m - q.rmse_change.mean).abs();
            Some(q.rmse_change.n as f64 * (h / margin).powi(2))
        })
        .fold(0.0, f64::max);
    let runs = if needed.is_finite() {
        format!("about {} runs per rate would resolve it", needed.ceil())
    } else {
        "one rate's mean change sits on the tolerance itself, so more runs alone need not resolve it".to_owned()
    };
    Some(format!(
        "{sensor}: the 95 % interval of the RMSE change against the maximum rate is up to \
         ±{:.1} cm (at {rate_hz} Hz, {n} runs per rate) and holds the {:.1} cm tolerance, so \
         γ is not resolved; {runs}",
        half_width * 100.0,
        tolerance_m * 100.0
    ))
}

/// f_min, γ and f_max of one sensor for the `asa:` block (ASA needs f_min < γ < f_max).
fn rate_params(
    curve: &[CurvePoint],
    gamma: f64,
    paper: RateParams,
    sensor: &str,
    notes: &mut Vec<String>,
) -> RateParams {
    let rates: Vec<f64> = curve.iter().map(|p| p.rate_hz).collect();
    let max_hz = rates.last().copied().unwrap_or(paper.max_hz);
    let below = |f: f64| {
        rates
            .iter()
            .copied()
            .filter(|&r| r < f)
            .fold(None, |a: Option<f64>, r| Some(a.map_or(r, |a| a.max(r))))
    };
    let mut gamma_hz = gamma;
    if gamma_hz >= max_hz {
        gamma_hz = below(max_hz).unwrap_or(max_hz / 2.0);
        notes.push(format!(
            "{sensor}: every rate below the maximum {max_hz} Hz loses ≥ the tolerance, so there \
             is nothing to save without losing accuracy; gamma_hz set to the next lower rate \
             {gamma_hz} Hz because ASA needs γ < f_max"
        ));
    }
    let min_hz = if paper.min_hz < gamma_hz {
        paper.min_hz
    } else {
        let m = below(gamma_hz).unwrap_or(gamma_hz / 2.0);
        notes.push(format!(
            "{sensor}: γ = {gamma_hz} Hz is not above the paper's f_min {} Hz; min_hz set to {m} Hz",
            paper.min_hz
        ));
        m
    };
    RateParams {
        min_hz,
        gamma_hz,
        max_hz,
        ..paper
    }
}

impl Characterization {
    /// The result as text: γ_u, γ_r, the saving, notes and the ready `asa:` block.
    pub fn text(&self) -> String {
        let mut out = format!(
            "// Fig. 5 characterization: γ_u = {} Hz, γ_r = {} Hz (paper: 7 Hz, 16 Hz); RMSE \
             within {:.1} cm of the maximum-rate RMSE; sensing-power saving at (γ_u, γ_r) {:.1} % \
             (paper ≈18 %)\n",
            self.gamma_u_hz,
            self.gamma_r_hz,
            self.tolerance_m * 100.0,
            self.saving * 100.0
        );
        for n in &self.notes {
            let _ = writeln!(out, "// note: {n}");
        }
        out.push_str(&asa_ron(&self.asa));
        out
    }
}

fn write_outputs(
    spec: &CharacterizeSpec,
    dir: &Path,
    c: &Characterization,
) -> Result<PathBuf, SweepError> {
    let mut csv = String::from(
        "sensor,rate_hz,uwb_hz,radar_hz,runs,rmse_mean_m,rmse_ci95_m,rmse_change_mean_m,rmse_change_ci95_m,sensing_power_w_mean\n",
    );
    let opt = |v: Option<f64>| v.map_or_else(String::new, |v| v.to_string());
    for (sensor, curve) in [("uwb", &c.uwb), ("radar", &c.radar)] {
        for p in curve {
            let (u, r) = if sensor == "uwb" {
                (p.rate_hz, RADAR_MAX_HZ)
            } else {
                (UWB_MAX_HZ, p.rate_hz)
            };
            let _ = writeln!(
                csv,
                "{sensor},{},{u},{r},{},{},{},{},{},{}",
                p.rate_hz,
                p.rmse.n,
                p.rmse.mean,
                opt(p.rmse.ci95_half_width),
                p.rmse_change.mean,
                opt(p.rmse_change.ci95_half_width),
                p.sensing_power_w
            );
        }
    }
    write_file(dir, "characterize.csv", csv.as_bytes())?;
    write_file(dir, "asa.ron", c.text().as_bytes())?;
    let panels = fig5_panels(c);
    let path = dir.join("fig5.png");
    plot::panels_png(
        &path,
        &format!(
            "Fig. 5 — error and sensing power vs rate ({}, {} seed(s) per rate); saving at (γ_u, γ_r): {:.1} % (paper ≈18 %)",
            super::scenario_names(&spec.scenarios),
            spec.seeds,
            c.saving * 100.0
        ),
        2,
        &panels,
        (1500, 1000),
    )?;
    Ok(path)
}

/// Paper §II-A: sensing power at the maximum rates, IMU 12.89 mW + UWB 0.67 W + radar 1.92 W.
const PAPER_SENSING_MAX_W: f64 = 0.012_89 + 0.67 + 1.92;

fn fig5_panels(c: &Characterization) -> Vec<Panel> {
    let err = |curve: &[CurvePoint]| {
        curve
            .iter()
            .map(|p| (p.rate_hz, p.rmse.mean * 100.0))
            .collect()
    };
    // The interval that decides γ: of the paired change against the maximum rate, cm.
    let change_ci = |curve: &[CurvePoint]| {
        curve
            .iter()
            .map(|p| p.rmse_change.ci95_half_width.unwrap_or(0.0) * 100.0)
            .collect()
    };
    let pow = |curve: &[CurvePoint]| {
        curve
            .iter()
            .map(|p| (p.rate_hz, p.sensing_power_w))
            .collect()
    };
    let gammas = |ours: f64, paper: f64, sym: &str| {
        vec![
            Guide {
                label: format!("simulated {sym} = {ours} Hz"),
                at: ours,
                color: plot::color(3),
                dashed: false,
            },
            Guide {
                label: format!("paper {sym} = {paper} Hz"),
                at: paper,
                color: plot::PAPER_COLOR,
                dashed: true,
            },
        ]
    };
    let tolerance = |curve: &[CurvePoint]| {
        curve.last().map(|p| Guide {
            label: format!("max-rate RMSE + {:.0} cm", c.tolerance_m * 100.0),
            at: (p.rmse.mean + c.tolerance_m) * 100.0,
            color: plot::color(6),
            dashed: true,
        })
    };
    let paper_power = vec![Guide {
        label: format!("paper: {PAPER_SENSING_MAX_W:.2} W at (10, 130) Hz"),
        at: PAPER_SENSING_MAX_W,
        color: plot::PAPER_COLOR,
        dashed: true,
    }];
    let power_range = |curve: &[CurvePoint]| {
        let lo = curve
            .iter()
            .map(|p| p.sensing_power_w)
            .fold(f64::INFINITY, f64::min);
        let hi = curve
            .iter()
            .map(|p| p.sensing_power_w)
            .fold(PAPER_SENSING_MAX_W, f64::max);
        let pad = 0.25 * (hi - lo).max(0.05);
        Some(((lo - pad).max(0.0), hi + pad))
    };
    vec![
        Panel {
            title: "RMSE vs UWB rate f_u (radar at 130 Hz)".into(),
            x_label: "UWB rate f_u (Hz)".into(),
            y_label: "RMSE (cm); bars: 95 % interval of the change vs f_max".into(),
            series: vec![Series {
                label: "simulated RMSE".into(),
                points: err(&c.uwb),
                color: 0,
                mark: Mark::LinePoints,
                y_err: change_ci(&c.uwb),
            }],
            vlines: gammas(c.gamma_u_hz, 7.0, "γ_u"),
            hlines: tolerance(&c.uwb).into_iter().collect(),
            ..Panel::default()
        },
        Panel {
            title: "RMSE vs radar rate f_r (UWB at 10 Hz), log scale".into(),
            x_label: "radar frame rate f_r (Hz, log scale)".into(),
            y_label: "RMSE (cm); bars: 95 % interval of the change vs f_max".into(),
            x_log: true,
            x_range: Some((0.9, 150.0)),
            series: vec![Series {
                label: "simulated RMSE".into(),
                points: err(&c.radar),
                color: 0,
                mark: Mark::LinePoints,
                y_err: change_ci(&c.radar),
            }],
            vlines: gammas(c.gamma_r_hz, 16.0, "γ_r"),
            hlines: tolerance(&c.radar).into_iter().collect(),
            ..Panel::default()
        },
        Panel {
            title: "Sensing power vs f_u (linear in f_u)".into(),
            x_label: "UWB rate f_u (Hz)".into(),
            y_label: "mean sensing power (W)".into(),
            y_range: power_range(&c.uwb),
            series: vec![Series {
                label: "simulated sensing power".into(),
                points: pow(&c.uwb),
                color: 1,
                mark: Mark::LinePoints,
                y_err: Vec::new(),
            }],
            hlines: paper_power.clone(),
            ..Panel::default()
        },
        Panel {
            title: "Sensing power vs f_r (linear in log f_r)".into(),
            x_label: "radar frame rate f_r (Hz, log scale)".into(),
            y_label: "mean sensing power (W)".into(),
            x_log: true,
            x_range: Some((0.9, 150.0)),
            y_range: power_range(&c.radar),
            series: vec![Series {
                label: "simulated sensing power".into(),
                points: pow(&c.radar),
                color: 1,
                mark: Mark::LinePoints,
                y_err: Vec::new(),
            }],
            hlines: paper_power,
            ..Panel::default()
        },
    ]
}
