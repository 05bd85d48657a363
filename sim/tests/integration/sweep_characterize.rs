//! `feel sweep --characterize` (the paper's Fig. 5) with a stand-in whose RMSE falls
//! exponentially with the rates: γ against the closed form, the saving against the power
//! model, the outputs, bad characterization files.
#![allow(clippy::unwrap_used, reason = "tests: a failed setup is a failed test")]

use std::fs;
use std::path::Path;

use crate::sweep_support::{
    A_M, B_R_M, B_U_M, TAU_R_HZ, TAU_U_HZ, assert_png, fake_run, scenarios_dir, scratch,
};
use feel_sensors::power::PowerModel;
use feel_sim::load_scenario;
use feel_sim::study::sweep::characterize::{PAPER_RADAR_HZ, PAPER_TOLERANCE_M, PAPER_UWB_HZ};
use feel_sim::study::sweep::{CharacterizeSpec, characterize, load_characterize, threshold_rate};

/// The closed-form threshold of RMSE(f) = a + b e^(−f/τ) against f_max: the curve is within
/// `tol` of RMSE(f_max) for f > f* = −τ ln(tol/b + e^(−f_max/τ)); γ is the lowest listed
/// rate above f*.
fn closed_form_gamma(rates: &[f64], b: f64, tau: f64, tol: f64) -> f64 {
    let f_max = *rates.last().unwrap();
    let f_star = -tau * (tol / b + (-f_max / tau).exp()).ln();
    rates.iter().copied().find(|&f| f > f_star).unwrap()
}

#[test]
fn threshold_rate_on_an_exponential_curve_is_the_closed_form() {
    for (b, tau, tol) in [
        (0.2, 2.0, 0.01),
        (0.3, 5.0, 0.01),
        (0.5, 20.0, 0.02),
        (0.05, 1.0, 0.01),
    ] {
        for rates in [&PAPER_UWB_HZ[..], &PAPER_RADAR_HZ[..]] {
            let curve: Vec<(f64, f64)> = rates
                .iter()
                .map(|&f| (f, A_M + b * (-f / tau).exp()))
                .collect();
            assert_eq!(
                threshold_rate(&curve, tol),
                Some(closed_form_gamma(rates, b, tau, tol)),
                "b {b} τ {tau} tol {tol} rates {rates:?}"
            );
        }
    }
}

#[test]
fn a_lucky_dip_at_a_low_rate_does_not_set_gamma() {
    // 2 Hz dips to the reference, 3–5 Hz are 2 cm worse: γ is 6 Hz, not 2 Hz.
    let curve = [
        (1.0, 0.30),
        (2.0, 0.10),
        (3.0, 0.12),
        (4.0, 0.12),
        (5.0, 0.12),
        (6.0, 0.105),
        (10.0, 0.10),
    ];
    assert_eq!(threshold_rate(&curve, 0.01), Some(6.0));
    assert_eq!(threshold_rate(&[], 0.01), None);
}

#[test]
fn characterization_finds_gamma_saving_and_a_pasteable_block() {
    let dir = scratch("characterize");
    let scenario = load_scenario(&scenarios_dir().join("e2-race-high.ron")).unwrap();
    let spec = CharacterizeSpec::paper("test", vec![scenario], 2);
    let c = characterize(&spec, &dir, 2, |s| Ok(fake_run(s))).unwrap();

    // The fake adds the same seed offset at every rate: γ is the noise-free closed form.
    let gamma_u = closed_form_gamma(&PAPER_UWB_HZ, B_U_M, TAU_U_HZ, PAPER_TOLERANCE_M);
    let gamma_r = closed_form_gamma(&PAPER_RADAR_HZ, B_R_M, TAU_R_HZ, PAPER_TOLERANCE_M);
    assert_eq!((c.gamma_u_hz, c.gamma_r_hz), (gamma_u, gamma_r));
    // With these curves: f*_u = 5.74 Hz → 6 Hz, f*_r = 17.0 Hz → 24 Hz.
    assert_eq!((gamma_u, gamma_r), (6.0, 24.0));

    // Saving at (γ_u, γ_r) from the power model directly.
    let m = PowerModel::default();
    let saving = 1.0 - m.sensing_w(gamma_u, gamma_r) / m.sensing_w(10.0, 130.0);
    assert!(
        (c.saving - saving).abs() < 1e-12,
        "{} vs {saving}",
        c.saving
    );
    assert_eq!(c.uwb.len(), PAPER_UWB_HZ.len());
    assert_eq!(c.radar.len(), PAPER_RADAR_HZ.len());

    // The block: paper f_min (5 Hz, 4 Hz) below γ, γ as found, maximum rates.
    assert_eq!(
        (c.asa.uwb.min_hz, c.asa.uwb.gamma_hz, c.asa.uwb.max_hz),
        (5.0, 6.0, 10.0)
    );
    assert_eq!(
        (c.asa.radar.min_hz, c.asa.radar.gamma_hz, c.asa.radar.max_hz),
        (4.0, 24.0, 130.0)
    );
    let text = fs::read_to_string(dir.join("asa.ron")).unwrap();
    assert!(
        text.contains("gamma_hz: 6.0") && text.contains("gamma_hz: 24.0"),
        "{text}"
    );

    let (header, rows) = crate::sweep_support::read_csv(&dir.join("characterize.csv"));
    assert_eq!(rows.len(), PAPER_UWB_HZ.len() + PAPER_RADAR_HZ.len());
    let power = crate::sweep_support::column(&header, &rows, "sensing_power_w_mean");
    // The first row is f_u = 1 Hz at f_r = 130 Hz.
    assert!((power[0] - m.sensing_w(1.0, 130.0)).abs() < 1e-12);
    // The seed offset cancels in the paired change: the UWB rows' change is exactly
    // 0.9·b_u·(e^(−f/τ_u) − e^(−10/τ_u)) (0.9: the stand-in's factor for the cluttered
    // world), with no spread, so γ is resolved and no note says otherwise.
    let change = crate::sweep_support::column(&header, &rows, "rmse_change_mean_m");
    let spread = crate::sweep_support::column(&header, &rows, "rmse_change_ci95_m");
    for (k, f) in PAPER_UWB_HZ.iter().enumerate() {
        let expected = 0.9 * B_U_M * ((-f / TAU_U_HZ).exp() - (-10.0 / TAU_U_HZ).exp());
        assert!(
            (change[k] - expected).abs() < 1e-12,
            "{f} Hz: {}",
            change[k]
        );
        assert!(spread[k].abs() < 1e-12, "{f} Hz: ±{}", spread[k]);
    }
    assert!(
        c.notes.iter().all(|n| !n.contains("not resolved")),
        "{:?}",
        c.notes
    );
    assert_png(&dir.join("fig5.png"));
}

/// A characterization of E2's race at 2 seeds whose RMSE is 10 cm at the maximum rates and
/// 10 cm plus `changes_m` (first seed, second seed) at every other rate, in `dir`; its notes
/// for `sensor` that say γ is not resolved.
fn unresolved_notes(name: &str, changes_m: (f64, f64), dir: &Path, sensor: &str) -> String {
    let scenario = load_scenario(&scenarios_dir().join("e2-race-high.ron")).unwrap();
    let first = feel_sim::study::batch::job_seed(&scenario.name, 0);
    let spec = CharacterizeSpec::paper(name, vec![scenario], 2);
    let c = characterize(&spec, dir, 1, |s| {
        let mut r = fake_run(s);
        r.estimators[0].rmse_m = 0.1;
        if (s.sensors.uwb_rate_hz, s.sensors.radar_rate_hz) != (10.0, 130.0) {
            r.estimators[0].rmse_m += if s.seed == first {
                changes_m.0
            } else {
                changes_m.1
            };
        }
        Ok(r)
    })
    .unwrap();
    c.notes
        .iter()
        .find(|n| n.starts_with(sensor) && n.contains("not resolved"))
        .unwrap_or_else(|| panic!("no {sensor} note in {:?}", c.notes))
        .clone()
}

#[test]
fn seeds_too_few_for_the_tolerance_are_named_with_the_runs_needed() {
    // Two seeds whose RMSE moves by +1 cm and −1 cm at every rate below the maximum: the
    // paired change is {+1, −1} cm, std √2 cm, and its 95 % half-width t(0.975, 1)·√2/√2 =
    // 12.706 cm. About a mean change of 0, the interval leaves the 1 cm tolerance behind at a
    // half-width under 1 cm: 2·12.706² = 322.9 → 323 runs per rate.
    let dir = scratch("unresolved");
    for sensor in ["UWB", "radar"] {
        let note = unresolved_notes("noisy", (0.01, -0.01), &dir, sensor);
        assert!(
            note.contains("±12.7 cm") && note.contains("about 323 runs per rate"),
            "{note}"
        );
    }
    let text = fs::read_to_string(dir.join("asa.ron")).unwrap();
    assert!(text.contains("not resolved"), "{text}");
}

#[test]
fn the_runs_needed_count_from_the_mean_change_to_the_tolerance() {
    // Two seeds whose RMSE moves by +0.9 and +0.3 cm at every rate below the maximum: the
    // paired change has mean 0.6 cm, std 0.3·√2 cm and 95 % half-width 12.706·0.3 = 3.812
    // cm, so the interval holds the 1 cm tolerance. It leaves it behind once the half-width
    // is under the 0.4 cm between mean and tolerance: 2·(3.812/0.4)² = 181.6 → 182 runs per
    // rate (counting to a half-width of 1 cm instead would say 30, fewer than it takes).
    let note = unresolved_notes("near", (0.009, 0.003), &scratch("near-tolerance"), "UWB");
    assert!(
        note.contains("±3.8 cm") && note.contains("about 182 runs per rate"),
        "{note}"
    );
}

#[test]
fn gamma_at_the_maximum_rate_still_gives_a_valid_block() {
    // RMSE falls by more than 1 cm up to the last step: γ = f_max; ASA needs γ < f_max.
    let dir = scratch("no-saving");
    let scenario = load_scenario(&scenarios_dir().join("e2-race-high.ron")).unwrap();
    let mut spec = CharacterizeSpec::paper("steep", vec![scenario], 1);
    spec.uwb_hz = vec![9.0, 10.0];
    let c = characterize(&spec, &dir, 1, |s| {
        let mut r = fake_run(s);
        r.estimators[0].rmse_m = 1.0 - 0.05 * s.sensors.uwb_rate_hz;
        Ok(r)
    })
    .unwrap();
    assert_eq!(c.gamma_u_hz, 10.0);
    assert!(c.asa.validate().is_ok(), "{:?}", c.asa);
    assert_eq!(c.asa.uwb.gamma_hz, 9.0);
    assert!(!c.notes.is_empty());
}

#[test]
fn bad_characterization_files_name_the_field() {
    let dir = scratch("bad-characterize");
    let e2 = scenarios_dir().join("e2-race-high.ron");
    for (name, body, needle) in [
        ("unknown", "uwb_rate: [1.0]", "uwb_rate"),
        ("no-max", "uwb_hz: [1.0, 5.0]", "field `uwb_hz`"),
        (
            "too-fast",
            "radar_hz: [1.0, 130.0, 200.0]",
            "field `radar_hz[2]`",
        ),
        ("tolerance", "tolerance_m: 0.0", "field `tolerance_m`"),
    ] {
        let path = dir.join(format!("{name}.ron"));
        fs::write(
            &path,
            format!(
                "Characterize(\n    scenarios: [{:?}],\n    {body},\n)\n",
                e2.display().to_string()
            ),
        )
        .unwrap();
        let err = load_characterize(&path).unwrap_err().to_string();
        assert!(err.contains(&path.display().to_string()), "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
    }
}

#[test]
fn until_resolved_doubles_the_seeds_until_every_interval_is_within_the_tolerance() {
    // Seed indices 0 and 1 move the RMSE by +1 and −1 cm at every rate below the maximum,
    // the others not at all. Paired change over n seeds: {+1, −1, 0, …} cm, mean 0, std
    // √(2/(n−1)), 95 % half-width t(0.975, n−1)·std/√n: n = 2: 12.71 cm; n = 4:
    // 3.182·0.816/2 = 1.30 cm; n = 8: 2.365·0.535/√8 = 0.447 cm. The interval holds the 1 cm
    // tolerance until n = 8: 2 → 4 → 8 seeds, resolved at 8; capped at 4, not.
    let scenario = load_scenario(&scenarios_dir().join("e2-race-high.ron")).unwrap();
    let seed = |k| feel_sim::study::batch::job_seed(&scenario.name, k);
    let (first, second) = (seed(0), seed(1));
    // A flat curve (10 cm at every rate), so only the noise is in question.
    let noisy = |s: &feel_sim::Scenario| {
        let mut r = fake_run(s);
        r.estimators[0].rmse_m = 0.10;
        if (s.sensors.uwb_rate_hz, s.sensors.radar_rate_hz) != (10.0, 130.0) {
            r.estimators[0].rmse_m += match s.seed {
                x if x == first => 0.01,
                x if x == second => -0.01,
                _ => 0.0,
            };
        }
        Ok(r)
    };
    for (cap, resolved, n) in [(8, true, 8), (4, false, 4)] {
        let dir = scratch(&format!("until-resolved-{cap}"));
        let spec = CharacterizeSpec {
            max_seeds: cap,
            ..CharacterizeSpec::paper("until", vec![scenario.clone()], 2)
        };
        let c = characterize(&spec, &dir, 1, noisy).unwrap();
        let widest = c
            .uwb
            .iter()
            .chain(&c.radar)
            .filter_map(|p| p.rmse_change.ci95_half_width)
            .fold(0.0, f64::max);
        let expected = if resolved { 0.00447 } else { 0.0130 };
        assert!((widest - expected).abs() < 5e-5, "cap {cap}: ±{widest} m");
        assert!(c.uwb.iter().all(|p| p.rmse_change.n == n), "cap {cap}");
        let note = if resolved {
            "resolved with 8 seed(s) per scenario and rate"
        } else {
            "not resolved at the cap of 4 seed(s)"
        };
        assert!(c.notes.iter().any(|x| x.contains(note)), "{:?}", c.notes);
    }
}

#[test]
fn a_rate_clearly_worse_than_the_tolerance_counts_as_resolved_however_wide() {
    // Every rate below the maximum loses 10 cm (seed index 0: +12, 1: +8): the paired
    // change's interval, 10 ± 12.706·2.83/√2 = 10 ± 25.4 cm, holds 1 cm: not resolved with
    // 2 seeds. With +12 and +11.9 cm: 11.95 ± 12.706·0.0707/√2 = 11.95 ± 0.64 cm, entirely
    // above 1 cm: a real loss, resolved though its interval is not within ±1 cm.
    let scenario = load_scenario(&scenarios_dir().join("e2-race-high.ron")).unwrap();
    let first = feel_sim::study::batch::job_seed(&scenario.name, 0);
    for (other, resolved) in [(0.08, false), (0.119, true)] {
        let dir = scratch(&format!("clearly-worse-{resolved}"));
        let spec = CharacterizeSpec::paper("worse", vec![scenario.clone()], 2);
        let c = characterize(&spec, &dir, 1, |s| {
            let mut r = fake_run(s);
            r.estimators[0].rmse_m = 0.10;
            if (s.sensors.uwb_rate_hz, s.sensors.radar_rate_hz) != (10.0, 130.0) {
                r.estimators[0].rmse_m += if s.seed == first { 0.12 } else { other };
            }
            Ok(r)
        })
        .unwrap();
        let unresolved = c.notes.iter().any(|n| n.contains("not resolved"));
        assert_eq!(unresolved, !resolved, "{:?}", c.notes);
    }
}
