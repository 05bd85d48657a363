//! `feel paper` on the real runner (ignored by default: minutes in a debug build). Measures
//! the wall time of the paper reproduction: `cargo test -p feel-sim --release --test
//! integration paper_real -- --ignored --nocapture`.
#![allow(clippy::unwrap_used, reason = "tests: a failed setup is a failed test")]

use std::time::Instant;

use crate::sweep_support::{scenarios_dir, scratch};
use feel_sim::study::paper::{paper, simulate, simulate_traced};

#[test]
#[ignore = "runs the real simulator: minutes in a debug build"]
fn paper_on_the_real_runner() {
    let seeds = std::env::var("FEEL_PAPER_SEEDS").map_or(1, |s| s.parse().unwrap());
    let dir = scratch("paper-real");
    let start = Instant::now();
    let report = paper(
        &dir,
        seeds,
        seeds,
        0,
        &scenarios_dir(),
        simulate,
        simulate_traced,
    )
    .unwrap();
    println!(
        "paper with {seeds} seed(s): {:.1} s wall; {:?}; report {}",
        start.elapsed().as_secs_f64(),
        report.table,
        report.report.display()
    );
}
