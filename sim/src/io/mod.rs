//! What a run writes: the trace and sample CSVs, the atomic file writer every output shares,
//! and Rerun recordings (later, the parts' native formats).
//!
//! Owns: [`output`] (atomic files, `--trace`, `--samples`), `record` and `recording` (Rerun;
//! feature `rerun`). May use: `run` (the observer interface and what it shows), `scenario`,
//! `vehicle` (the footprint drawn), `error`.

pub mod output;
#[cfg(feature = "rerun")]
pub mod record;
#[cfg(feature = "rerun")]
pub mod recording;
