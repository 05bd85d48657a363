//! FEEL simulator: world and scenario files, the rapier2d differential-drive vehicle, the
//! 1 kHz closed loop of physics, sensors, fusion and ASA, metrics, recording and batches.

pub mod batch;
pub mod bench;
pub mod metrics;
pub mod output;
pub mod physics;
#[cfg(feature = "rerun")]
pub mod record;
#[cfg(feature = "rerun")]
pub mod recording;
pub mod runner;
pub mod summary;
// ASA tuning sweeps, the paper reproduction and their figures (issue 6).
pub mod paper;
pub mod plot;
pub mod sweep;

pub use summary::RunSummary;
pub mod check;
pub mod controller;
pub mod error;
pub mod scenario;
pub mod spec;
pub mod track;
pub mod vehicle;
pub mod world;

pub use check::check_file;
pub use controller::ControllerParams;
pub use error::{LoadError, SimError};
pub use scenario::{ControlSource, Fault, Scenario, SensorSettings, load_scenario};
pub use track::Track;
pub use vehicle::{VehicleParams, VehicleSim};
pub use world::{Obstacle, Shape, World, load_world};
