//! `feel paper` with a deterministic stand-in for the simulator: the report and every figure
//! are written, the report carries the paper's numbers beside the simulated ones, and the
//! outputs do not depend on the thread count.
#![allow(clippy::unwrap_used, reason = "tests: a failed setup is a failed test")]

use std::fs;

use crate::sweep_support::{assert_png, fake_run, fake_trace, scenarios_dir, scratch};
use feel_sim::study::paper::paper;

#[test]
fn paper_writes_the_report_and_every_figure() {
    let dir = scratch("paper");
    let report = paper(
        &dir,
        2,
        2,
        2,
        &scenarios_dir(),
        |s| Ok(fake_run(s)),
        |s| Ok(fake_trace(s)),
    )
    .unwrap();
    let text = fs::read_to_string(&report.report).unwrap();
    assert!(!text.is_empty());
    for fig in [
        "fig4a.png",
        "fig4b.png",
        "fig4c.png",
        "fig5.png",
        "fig6.png",
    ] {
        assert!(text.contains(&format!("]({fig})")), "report.md links {fig}");
        assert!(report.figures.contains(&dir.join(fig)), "{fig}");
        assert_png(&dir.join(fig));
    }
    // The paper's published numbers appear beside the simulated ones.
    for paper_value in [
        "8.57", "6.85", "3.15", "6.94", "4.19", "| 7 |", "| 16 |", "≈18 %",
    ] {
        assert!(
            text.contains(paper_value),
            "report.md lacks the paper's {paper_value}"
        );
    }
    // Table I from the stand-in: best FEEL RMSE at 4 km/h is the cluttered world's (×0.9).
    let best = 0.9 * crate::sweep_support::rmse_at(10.0, 130.0);
    let offsets: f64 = (0..2)
        .map(|k| {
            crate::sweep_support::noise(feel_sim::study::batch::job_seed("e2-straight-high", k))
        })
        .sum::<f64>()
        / 2.0;
    assert!(report.table.max_accuracy_m <= best + offsets + 1e-9);
    assert_eq!(report.table.speed_kmh, 4.0);
    // The whole system at maximum rates is the paper's 4.19 W by the power model's calibration.
    assert!(
        (report.table.power_w - 4.19).abs() < 1e-9,
        "{}",
        report.table.power_w
    );
    for csv in [
        "matrix.csv",
        "characterize.csv",
        "fig6_trace.csv",
        "asa.ron",
    ] {
        assert!(fs::metadata(dir.join(csv)).unwrap().len() > 0, "{csv}");
    }
}

#[test]
fn paper_outputs_do_not_depend_on_threads() {
    let dir = scratch("paper-threads");
    for (sub, threads) in [("one", 1), ("two", 2)] {
        paper(
            &dir.join(sub),
            1,
            1,
            threads,
            &scenarios_dir(),
            |s| Ok(fake_run(s)),
            |s| Ok(fake_trace(s)),
        )
        .unwrap();
    }
    for f in ["report.md", "matrix.csv", "fig4a.png", "fig6.png"] {
        assert_eq!(
            fs::read(dir.join("one").join(f)).unwrap(),
            fs::read(dir.join("two").join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn paper_rejects_zero_seeds() {
    let dir = scratch("paper-zero");
    let err = paper(
        &dir,
        0,
        0,
        1,
        &scenarios_dir(),
        |s| Ok(fake_run(s)),
        |s| Ok(fake_trace(s)),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("--seeds"), "{err}");
}
