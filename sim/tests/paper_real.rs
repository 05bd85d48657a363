//! `feel paper` on the real runner (ignored by default: minutes in a debug build). Measures
//! the wall time of the paper reproduction: `cargo test -p feel-sim --release --test
//! paper_real -- --ignored --nocapture`.
#![allow(clippy::unwrap_used, reason = "tests: a failed setup is a failed test")]

mod sweep_support;

use std::time::Instant;

use feel_sim::paper::{TracePoint, paper};
use feel_sim::runner::{ObserveError, Observer, TickView, run};
use feel_sim::{RunSummary, Scenario};
use sweep_support::{scenarios_dir, scratch};

/// Collects the runner's 10 ms ticks as trace points.
#[derive(Default)]
struct Trace(Vec<TracePoint>);

impl Observer for Trace {
    fn tick(&mut self, v: &TickView<'_>) -> Result<(), ObserveError> {
        self.0.push(TracePoint {
            t_s: v.truth.t_us as f64 * 1e-6,
            x_m: v.truth.position_m.x,
            y_m: v.truth.position_m.y,
            heading_rad: v.truth.heading_rad,
            err_m: v.estimates.first().map_or(f64::NAN, |e| e.error_m),
            f_uwb_hz: v.f_uwb_hz,
            f_radar_hz: v.f_radar_hz,
            sensing_power_w: v.sensing_power_w,
            nearest_m: v.nearest_m,
        });
        Ok(())
    }
}

fn real_run(s: &Scenario) -> Result<RunSummary, String> {
    run(s, &mut [])
        .map(|o| o.summary)
        .map_err(|e| e.to_string())
}

fn real_trace(s: &Scenario) -> Result<(RunSummary, Vec<TracePoint>), String> {
    let mut trace = Trace::default();
    let outcome = run(s, &mut [&mut trace]).map_err(|e| e.to_string())?;
    Ok((outcome.summary, trace.0))
}

#[test]
#[ignore = "runs the real simulator: minutes in a debug build"]
fn paper_on_the_real_runner() {
    let seeds = std::env::var("FEEL_PAPER_SEEDS").map_or(1, |s| s.parse().unwrap());
    let dir = scratch("paper-real");
    let start = Instant::now();
    let report = paper(&dir, seeds, 0, &scenarios_dir(), real_run, real_trace).unwrap();
    println!(
        "paper with {seeds} seed(s): {:.1} s wall; {:?}; report {}",
        start.elapsed().as_secs_f64(),
        report.table,
        report.report.display()
    );
}
