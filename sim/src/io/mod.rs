//! What a run writes: the trace and sample CSVs, the atomic file writer every output shares,
//! the parts' native formats (`--native`), and Rerun recordings.
//!
//! Owns: [`output`] (atomic files, `--trace`, `--samples`), [`native`] (`--native`), `record` and `recording` (Rerun;
//! feature `rerun`). May use: `run` (the observer interface and what it shows), `scenario`,
//! `vehicle` (the footprint drawn), `error`.

pub mod native;
pub mod output;
#[cfg(feature = "rerun")]
pub mod record;
#[cfg(feature = "rerun")]
pub mod recording;
