//! `feel sweep` with a deterministic stand-in for the simulator: the Pareto front against a
//! brute-force computation, the recommendation, paired seeds, thread-count invariance, the
//! committed sweep files, and bad sweep files.
#![allow(clippy::unwrap_used, reason = "tests: a failed setup is a failed test")]

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::sweep_support::{assert_png, column, fake_run, read_csv, scenarios_dir, scratch};
use feel_sim::load_scenario;
use feel_sim::study::batch::job_seed;
use feel_sim::study::sweep::{
    AccuracyBudget, Setting, SweepError, SweepReport, load_sweep, pareto_front, recommend,
    run_sweep,
};
use proptest::prelude::*;

/// Brute force: i is non-dominated iff no j is ≤ in both and < in one.
fn brute_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut out: Vec<usize> = (0..points.len())
        .filter(|&i| {
            !(0..points.len()).any(|j| {
                let (a, b) = (points[j], points[i]);
                a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1)
            })
        })
        .collect();
    out.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
            .then(a.cmp(&b))
    });
    out
}

proptest! {
    /// Coarse coordinates force ties and duplicates, the cases a sort-based method can miss.
    #[test]
    fn pareto_front_is_exactly_the_non_dominated_set(
        raw in prop::collection::vec((0u8..12, 0u8..12), 0..40)
    ) {
        let points: Vec<(f64, f64)> = raw.iter().map(|&(e, r)| (f64::from(e), f64::from(r) * 0.01)).collect();
        prop_assert_eq!(pareto_front(&points), brute_front(&points));
    }

    #[test]
    fn recommendation_is_the_cheapest_point_within_budget(
        raw in prop::collection::vec((0u8..12, 0u8..12), 1..40),
        budget in 0u8..12,
    ) {
        let points: Vec<(f64, f64)> = raw.iter().map(|&(e, r)| (f64::from(e), f64::from(r))).collect();
        let budget = f64::from(budget);
        let within: Vec<usize> = (0..points.len()).filter(|&i| points[i].1 <= budget).collect();
        match recommend(&points, budget) {
            None => prop_assert!(within.is_empty()),
            Some(k) => {
                prop_assert!(points[k].1 <= budget);
                let cheapest = within.iter().map(|&i| points[i].0).fold(f64::INFINITY, f64::min);
                prop_assert_eq!(points[k].0, cheapest);
                // And it lies on the front (a cheaper point within budget would dominate it).
                prop_assert!(brute_front(&points).contains(&k));
            }
        }
    }
}

#[test]
fn non_finite_points_are_never_on_the_front() {
    let points = [
        (1.0, f64::NAN),
        (2.0, 0.5),
        (f64::INFINITY, 0.1),
        (3.0, 0.4),
    ];
    assert_eq!(pareto_front(&points), vec![1, 3]);
}

/// A sweep file in `dir` over the repository's asa-demo scenario.
fn write_sweep(dir: &Path, body: &str) -> PathBuf {
    let path = dir.join("sweep.ron");
    let demo = scenarios_dir().join("asa-demo.ron");
    let text = format!(
        "Sweep(\n    scenarios: [{:?}],\n{body})\n",
        demo.display().to_string()
    );
    fs::write(&path, text).unwrap();
    path
}

/// asa-demo.ron with its `asa:` and `sensors:` lines replaced by `block` (comment lines
/// dropped; the maximum rates added when the block has no `sensors:`), loaded.
fn paste_into_demo(dir: &Path, block: &str) -> feel_sim::Scenario {
    use std::fmt::Write as _;
    let demo_text = fs::read_to_string(scenarios_dir().join("asa-demo.ron")).unwrap();
    let start = demo_text.find("    asa: Some((").unwrap();
    let end = demo_text.find("    sensors:").unwrap();
    let mut body =
        block
            .lines()
            .filter(|l| !l.starts_with("//"))
            .fold(String::new(), |mut o, l| {
                let _ = writeln!(o, "    {l}");
                o
            });
    if !body.contains("sensors:") {
        body.push_str("    sensors: (uwb: (rate_hz: 10.0), radar: (rate_hz: 130.0)),\n");
    }
    let rest = demo_text[end..].split_once('\n').unwrap().1;
    // The world path is relative to the scenario file: make it absolute for the copy.
    let world = scenarios_dir().join("../worlds/office.ron");
    let pasted = format!("{}{body}{rest}", &demo_text[..start]).replace(
        "\"../worlds/office.ron\"",
        &format!("{:?}", world.display().to_string()),
    );
    let path = dir.join("pasted.ron");
    fs::write(&path, pasted).unwrap();
    load_scenario(&path).unwrap()
}

const GRID: &str = "    seeds: 3,
    asa: (
        theta_deg: [5.0, 10.0, 20.0],
        near_m: [0.5, 1.0],
        radar: (min_hz: [4.0, 20.0], gamma_hz: [16.0, 32.0]),
    ),
    fixed: (uwb_hz: [5.0, 10.0], radar_hz: [16.0, 130.0]),
    budget: (rmse_m: 0.07),
";

#[test]
fn sweep_writes_points_front_and_recommendation() {
    let dir = scratch("grid");
    let spec = load_sweep(&write_sweep(&dir, GRID)).unwrap();
    // 3 θ' × 2 d' × (2 × 2 radar pairs − (20, 16) with f_min ≥ γ) + 2 × 2 fixed.
    assert_eq!(spec.skipped, 3 * 2);
    assert_eq!(spec.points.len(), 3 * 2 * 3 + 4);

    let seen: Mutex<BTreeMap<String, Vec<u64>>> = Mutex::new(BTreeMap::new());
    let out = dir.join("out");
    let report = run_sweep(&spec, &out, 2, |s| {
        let key = format!("{:?}/{:?}", s.asa, s.sensors);
        seen.lock().unwrap().entry(key).or_default().push(s.seed);
        Ok(fake_run(s))
    })
    .unwrap();

    // Paired seeds: every point ran exactly job_seed(name, 0..3).
    let expected: Vec<u64> = (0..3).map(|k| job_seed("asa-demo", k)).collect();
    let seen = seen.into_inner().unwrap();
    assert_eq!(seen.len(), spec.points.len());
    for seeds in seen.values() {
        let mut s = seeds.clone();
        s.sort_unstable();
        let mut e = expected.clone();
        e.sort_unstable();
        assert_eq!(s, e);
    }

    // points.csv: every point; the front and the recommendation recomputed from it.
    let (header, rows) = read_csv(&out.join("points.csv"));
    assert_eq!(rows.len(), spec.points.len());
    let energy = column(&header, &rows, "sensing_j_mean");
    let rmse = column(&header, &rows, "rmse_mean_m");
    let scores: Vec<(f64, f64)> = energy.iter().copied().zip(rmse.iter().copied()).collect();
    let front = brute_front(&scores);
    assert_eq!(report.front, front);
    let (ph, prow) = read_csv(&out.join("pareto.csv"));
    let listed: Vec<usize> = column(&ph, &prow, "point")
        .iter()
        .map(|&p| p as usize)
        .collect();
    assert_eq!(listed, front);
    assert!(
        front.len() >= 2,
        "a trade-off needs at least two front points: {front:?}"
    );

    let within: Vec<usize> = (0..scores.len()).filter(|&i| scores[i].1 <= 0.07).collect();
    assert!(
        !within.is_empty() && within.len() < scores.len(),
        "the budget must split the grid"
    );
    let cheapest = within
        .iter()
        .copied()
        .min_by(|&a, &b| scores[a].0.total_cmp(&scores[b].0))
        .unwrap();
    assert_eq!(report.recommended, Some(cheapest));
    // Mean RMSE over the seeds: the noise-free value plus the mean seed offset.
    let mean_noise: f64 = expected
        .iter()
        .map(|&s| crate::sweep_support::noise(s))
        .sum::<f64>()
        / 3.0;
    let p = &report.points[cheapest];
    let (u, r) = crate::sweep_support::rates(&{
        let mut s = load_scenario(&scenarios_dir().join("asa-demo.ron")).unwrap();
        p.setting.apply(&mut s);
        s
    });
    assert!((p.rmse.mean - (crate::sweep_support::rmse_at(u, r) + mean_noise)).abs() < 1e-12);

    // The recommended block pastes into a scenario file, and it loads to that setting; so do
    // the blocks of an ASA and of a fixed-rate point.
    let block = fs::read_to_string(out.join("recommended.ron")).unwrap();
    assert_eq!(block, report.recommendation());
    assert!(
        matches!(p.setting, Setting::Asa(_)),
        "budget chosen so ASA wins: {:?}",
        p.setting
    );
    let first_fixed = spec
        .points
        .iter()
        .find(|s| matches!(s, Setting::Fixed { .. }))
        .unwrap();
    for (block, setting) in [
        (block.as_str(), &p.setting),
        (&spec.points[0].ron_block(), &spec.points[0]),
        (&first_fixed.ron_block(), first_fixed),
    ] {
        let loaded = paste_into_demo(&dir, block);
        let mut expected = loaded.clone();
        setting.apply(&mut expected);
        assert_eq!(loaded.asa, expected.asa, "{block}");
        assert_eq!(loaded.sensors, expected.sensors, "{block}");
    }
    assert_png(&out.join("pareto.png"));
}

#[test]
fn sweep_outputs_do_not_depend_on_threads() {
    let dir = scratch("threads");
    let spec = load_sweep(&write_sweep(&dir, GRID)).unwrap();
    let run = |s: &feel_sim::Scenario| Ok(fake_run(s));
    run_sweep(&spec, &dir.join("one"), 1, run).unwrap();
    run_sweep(&spec, &dir.join("two"), 2, run).unwrap();
    for f in ["points.csv", "pareto.csv", "recommended.ron", "pareto.png"] {
        assert_eq!(
            fs::read(dir.join("one").join(f)).unwrap(),
            fs::read(dir.join("two").join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn a_failed_run_names_point_scenario_and_seed() {
    let dir = scratch("fail");
    let spec = load_sweep(&write_sweep(&dir, GRID)).unwrap();
    let err = run_sweep(&spec, &dir.join("out"), 1, |s| {
        if s.asa.is_none() {
            Err("the vehicle left the room".into())
        } else {
            Ok(fake_run(s))
        }
    })
    .unwrap_err()
    .to_string();
    assert!(err.contains("fixed"), "{err}");
    assert!(err.contains("asa-demo"), "{err}");
    assert!(err.contains("seed index"), "{err}");
    assert!(err.contains("the vehicle left the room"), "{err}");
}

#[test]
fn committed_sweep_files_load() {
    let spec = load_sweep(&scenarios_dir().join("sweeps/asa-thresholds.ron")).unwrap();
    assert_eq!(spec.points.len(), 3 * 3 * 2 * 3 + 4);
    assert_eq!(spec.budget, AccuracyBudget::AboveMaxRates(0.01));
    let c = feel_sim::study::sweep::load_characterize(
        &scenarios_dir().join("sweeps/fig5-characterize.ron"),
    )
    .unwrap();
    assert_eq!(c.scenarios[0].name, "e2-race-high");
    assert_eq!(
        c.uwb_hz,
        feel_sim::study::sweep::characterize::PAPER_UWB_HZ.to_vec()
    );
    assert_eq!(
        c.radar_hz,
        feel_sim::study::sweep::characterize::PAPER_RADAR_HZ.to_vec()
    );
}

/// The error text of loading a sweep file with `body`.
fn load_error(name: &str, body: &str) -> (PathBuf, SweepError) {
    let dir = scratch(name);
    let path = write_sweep(&dir, body);
    let err = load_sweep(&path).unwrap_err();
    (path, err)
}

#[test]
fn unknown_field_names_file_line_and_field() {
    let (path, err) = load_error(
        "unknown",
        "    seeds: 2,\n    asa: (theta_deg: [10.0], gama_hz: [7.0]),\n    budget: (rmse_m: 0.1),\n",
    );
    let text = err.to_string();
    assert!(text.contains(&path.display().to_string()), "{text}");
    assert!(text.contains("gama_hz"), "{text}");
    assert!(text.contains(":4:"), "line 4 expected: {text}");
}

#[test]
fn bad_values_name_field_line_and_value() {
    let (path, err) = load_error(
        "bad-gamma",
        "    seeds: 2,\n    asa: (\n        radar: (gamma_hz: [16.0, 500.0]),\n    ),\n    budget: (rmse_m: 0.1),\n",
    );
    let text = err.to_string();
    assert!(
        text.starts_with(&format!("{}:5:", path.display())),
        "{text}"
    );
    assert!(text.contains("asa.radar.gamma_hz[1]"), "{text}");
    assert!(text.contains("500"), "{text}");
    assert!(text.contains("130"), "the allowed maximum: {text}");

    // A period has no upper bound, and the message names none (it used to print f64::MAX in
    // 309 digits).
    let (_, err) = load_error(
        "bad-period",
        "    seeds: 2,\n    asa: (period_s: [0.5, -1.0]),\n    budget: (rmse_m: 0.1),\n",
    );
    assert!(
        err.to_string()
            .ends_with("field `asa.period_s[1]`: value -1: allowed: a number > 0, s"),
        "{err}"
    );

    for (name, body, field) in [
        (
            "zero-seeds",
            "    seeds: 0,\n    fixed: (),\n    budget: (rmse_m: 0.1),\n",
            "seeds",
        ),
        ("no-grid", "    budget: (rmse_m: 0.1),\n", "asa"),
        (
            "budget",
            "    fixed: (),\n    budget: (rmse_m: -1.0),\n",
            "budget.rmse_m",
        ),
        (
            "budget-margin",
            "    fixed: (),\n    budget: (above_max_rates_m: -0.01),\n",
            "budget.above_max_rates_m",
        ),
        (
            "budget-both",
            "    fixed: (),\n    budget: (rmse_m: 0.1, above_max_rates_m: 0.01),\n",
            "budget",
        ),
        ("budget-none", "    fixed: (),\n    budget: (),\n", "budget"),
        (
            "empty",
            "    fixed: (uwb_hz: []),\n    budget: (rmse_m: 0.1),\n",
            "fixed.uwb_hz",
        ),
        // Below the paper's 1 Hz the radar's power model turns negative.
        (
            "slow-radar",
            "    fixed: (radar_hz: [16.0, 0.001]),\n    budget: (rmse_m: 0.1),\n",
            "fixed.radar_hz[1]",
        ),
        (
            "slow-asa",
            "    asa: (uwb: (min_hz: [0.5])),\n    budget: (rmse_m: 0.1),\n",
            "asa.uwb.min_hz[0]",
        ),
    ] {
        let (_, err) = load_error(name, body);
        let text = err.to_string();
        assert!(text.contains(&format!("field `{field}`")), "{name}: {text}");
    }
}

#[test]
fn a_characterization_file_is_not_a_sweep() {
    let err = load_sweep(&scenarios_dir().join("sweeps/fig5-characterize.ron"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("--characterize"), "{err}");
}

/// The sweep of [`the_pick_is_the_cheapest_whose_paired_upper_bound_meets_the_budget`] with
/// the budget line `budget`: its report and the indices of the noisy and the steady point.
fn paired_pick(name: &str, budget: &str) -> (SweepReport, usize, usize) {
    let dir = scratch(name);
    let spec = load_sweep(&write_sweep(
        &dir,
        &format!(
            "    seeds: 3,\n    fixed: (uwb_hz: [5.0, 7.0], radar_hz: [16.0]),\n    {budget}\n"
        ),
    ))
    .unwrap();
    let base = load_scenario(&scenarios_dir().join("asa-demo.ron")).unwrap();
    let seeds: Vec<u64> = (0..3)
        .map(|k| feel_sim::study::batch::job_seed(&base.name, k))
        .collect();
    let report = run_sweep(&spec, &dir.join("out"), 1, |s| {
        let mut r = fake_run(s);
        let k = seeds.iter().position(|&x| x == s.seed).unwrap();
        r.estimators[0].rmse_m = match (s.sensors.uwb_rate_hz, s.sensors.radar_rate_hz) {
            (10.0, 130.0) => 0.10,
            (5.0, 16.0) => 0.11 + [-0.03, 0.0, 0.03][k],
            _ => 0.11,
        };
        Ok(r)
    })
    .unwrap();
    let at = |u: f64, r: f64| {
        report
            .points
            .iter()
            .position(|p| {
                p.setting
                    == Setting::Fixed {
                        uwb_hz: u,
                        radar_hz: r,
                    }
            })
            .unwrap()
    };
    let (noisy, steady) = (at(5.0, 16.0), at(7.0, 16.0));
    (report, noisy, steady)
}

/// The pick is the cheapest point whose upper 95 % bound of the mean RMSE, paired against the
/// same seeds at the maximum rates, is within the budget. Three fixed points, 3 seeds, RMSE
/// 10 cm at the maximum rates; (5, 16) Hz, the cheapest, 11 cm + seed offsets {−3, 0, +3} cm:
/// mean 11 cm, paired change 1 ± t(0.975, 2)·3/√3 = 1 ± 7.45 cm, upper bound 18.45 cm over the
/// 12 cm budget; (7, 16) Hz, 11 cm flat: change 1 ± 0 cm, upper 11 cm: the pick. The noisy
/// point is within 5 % of its energy and their paired difference, −0 ± 7.45 cm, holds 0: the
/// one neighbour it cannot be told apart from.
#[test]
fn the_pick_is_the_cheapest_whose_paired_upper_bound_meets_the_budget() {
    let (report, noisy, steady) = paired_pick("paired-pick", "budget: (rmse_m: 0.12),");
    let p = &report.points[noisy];
    let expected_hw = 4.302_652_73 * 0.03 / 3f64.sqrt(); // t(0.975, 2) · std 3 cm / √3
    assert!((p.rmse_change.ci95_half_width.unwrap() - expected_hw).abs() < 1e-9);
    assert!((p.rmse_upper95_m().unwrap() - (0.11 + expected_hw)).abs() < 1e-9);
    assert!(report.points[noisy].sensing_j < report.points[steady].sensing_j);
    assert_eq!(report.recommended, Some(steady));
    let text = report.recommendation();
    assert!(text.contains("11.00 cm ≤ 12.00 cm"), "{text}");
    assert!(text.contains("+1.00 ± 0.00 cm"), "{text}");
    assert_eq!(report.indistinct, vec![noisy], "{text}");
}

/// A budget above the maximum rates is the maximum-rate runs' mean RMSE (10 cm here) plus the
/// margin: 2 cm gives the 12 cm of the absolute budget above and the same pick; 0.5 cm gives
/// 10.5 cm, which the steady point's 11 cm misses, and the grid (without the maximum rates)
/// then has no pick.
#[test]
fn a_budget_above_the_maximum_rates_adds_its_margin_to_their_mean() {
    let (report, _, steady) = paired_pick("above-max", "budget: (above_max_rates_m: 0.02),");
    assert_eq!(report.budget, AccuracyBudget::AboveMaxRates(0.02));
    assert!((report.budget_rmse_m - 0.12).abs() < 1e-12);
    assert_eq!(report.recommended, Some(steady));
    let text = report.recommendation();
    assert!(
        text.contains("11.00 cm ≤ 12.00 cm, the maximum rates' 10.00 cm + 2.00 cm (mean"),
        "{text}"
    );

    let (report, _, _) = paired_pick("above-max-tight", "budget: (above_max_rates_m: 0.005),");
    assert!((report.budget_rmse_m - 0.105).abs() < 1e-12);
    assert_eq!(report.recommended, None);
    let text = report.recommendation();
    assert!(
        text.contains("budget of 10.50 cm, the maximum rates' 10.00 cm + 0.50 cm (best: 11.00 cm)"),
        "{text}"
    );
}

/// One run per grid point gives no 95 % interval: the sweep holds no point to the budget
/// (even one whose single run meets it), says why, and leaves the bound empty in the CSV.
#[test]
fn one_run_per_point_recommends_nothing_and_says_why() {
    let dir = scratch("one-run");
    let spec = load_sweep(&write_sweep(
        &dir,
        "    seeds: 1,\n    fixed: (uwb_hz: [5.0], radar_hz: [16.0]),\n    budget: (rmse_m: 0.12),\n",
    ))
    .unwrap();
    let out = dir.join("out");
    let report = run_sweep(&spec, &out, 1, |s| {
        let mut r = fake_run(s);
        r.estimators[0].rmse_m = 0.05;
        Ok(r)
    })
    .unwrap();
    assert!(report.points.iter().all(|p| p.rmse_upper95_m().is_none()));
    assert_eq!(report.recommended, None);
    let text = report.recommendation();
    assert!(text.contains("`seeds: 2` or more"), "{text}");
    let csv = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|&h| h == "rmse_upper95_m").unwrap();
    for row in csv.lines().skip(1) {
        assert_eq!(row.split(',').nth(column), Some(""), "{row}");
    }
}

/// A characterization given to `feel sweep`, or a sweep to `--characterize`, is refused at
/// the line of its first name, past the comments above it, with the command that takes it.
#[test]
fn a_file_of_the_other_kind_is_refused_at_its_name() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let characterize = repo.join("scenarios/sweeps/fig5-characterize.ron");
    let err = load_sweep(&characterize).unwrap_err().to_string();
    assert!(
        err.starts_with(&format!(
            "{}:7: field `Characterize`",
            characterize.display()
        )) && err.ends_with("run a `Characterize(...)` file with `feel sweep --characterize FILE`"),
        "{err}"
    );
    let sweep = repo.join("scenarios/sweeps/asa-thresholds.ron");
    let err = feel_sim::study::sweep::load_characterize(&sweep)
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with(&format!("{}:11: field `Sweep`", sweep.display()))
            && err.ends_with("run a `Sweep(...)` file with `feel sweep FILE`"),
        "{err}"
    );
}
