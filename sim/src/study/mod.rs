//! Studies built from many runs: batches over scenarios × seeds (sharded, resumable), ASA
//! sweeps and the Fig. 5 characterization, the paper report, their plots, and the speed bench.
//!
//! Owns: [`batch`], [`sweep`], [`paper`], [`plot`], [`bench`]. May use: `run`, `io`,
//! `scenario`, `site`, `vehicle`, `error`.

pub mod batch;
pub mod bench;
pub mod paper;
pub mod plot;
pub mod sweep;
