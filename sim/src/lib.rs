//! FEEL simulator: world and scenario files, the rapier2d differential-drive vehicle, the
//! 1 kHz closed loop of physics, sensors, fusion and ASA, metrics, recording and batches.

pub mod summary;

pub use summary::RunSummary;
