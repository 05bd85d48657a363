//! `feel check FILE.ron`: tells a world file from a scenario file, validates it and describes
//! what it holds.

use std::path::Path;

use super::{load_scenario, scenario_summary};
use crate::error::{LoadError, first_identifier, read_text};
use crate::site::world::{load_world, world_summary};

/// Validates a world or scenario file (told apart by the `World(` or `Scenario(` it starts
/// with) and returns a short human-readable summary of it, or the first error.
pub fn check_file(path: &Path) -> Result<String, LoadError> {
    let text = read_text(path)?;
    if first_identifier(&text).as_deref() == Some("World") {
        load_world(path).map(|w| world_summary(&w))
    } else {
        load_scenario(path).map(|s| scenario_summary(&s))
    }
}
