//! FEEL simulator: world and scenario files, the rapier2d differential-drive vehicle, the
//! 1 kHz closed loop of physics, sensors, fusion and ASA, metrics, recording and batches.
//!
//! The folders are the stages a sample passes through (docs/architecture.md): [`site`] (the
//! world), [`vehicle`] (physics and control), [`scenario`] (a scenario file: site, vehicle,
//! sensors, estimators), [`run`] (the loop: source → fusion → metrics and observers), [`io`]
//! (files and recordings a run writes), [`study`] (batches, sweeps, the paper report). Each
//! folder uses only those before it; `.ci/module-graph.py` checks it.

pub mod angle;
pub mod error;
pub mod io;
pub mod run;
pub mod scenario;
pub mod site;
pub mod study;
pub mod vehicle;

pub use error::{LoadError, SimError};
pub use run::summary::RunSummary;
pub use scenario::check::check_file;
pub use scenario::{ControlSource, Fault, Scenario, SensorSettings, load_scenario};
pub use site::{Obstacle, Shape, World, load_world};
pub use vehicle::{ControllerParams, Track, VehicleParams, VehicleSim};
