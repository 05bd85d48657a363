//! `feel check FILE.ron`: tells a world file from a scenario file, validates it and describes
//! what it holds.

use std::fmt::Write as _;
use std::path::Path;

use super::overlay::{Origin, Setting};
use super::{load_scenario, scenario_summary};
use crate::error::{LoadError, first_identifier, invalid, read_text};
use crate::site::as_built::{AsBuilt, Site};
use crate::site::world::{load_world, world_summary};

/// Validates a world or scenario file (told apart by the `World(` or `Scenario(` it starts
/// with) and returns a short human-readable summary of it, or the first error: what it
/// holds, and how the room is built at `site` (default: the scenario's site, or site 0 of a
/// world; a world's clutter is placed only by a scenario, clear of its track). A scenario's
/// parameters are listed with their origins: those set by a file or the scenario, or with
/// `all` every one.
pub fn check_file(path: &Path, site: Option<u64>, all: bool) -> Result<String, LoadError> {
    let text = read_text(path)?;
    let with_site = |a: Option<AsBuilt>| match site {
        Some(site_seed) => Some(AsBuilt {
            site_seed,
            ..a.unwrap_or_default()
        }),
        None => a,
    };
    if first_identifier(&text).as_deref() == Some("World") {
        let world = load_world(path)?;
        let built = Site::without_clutter(&world, with_site(Some(AsBuilt::default())));
        let clutter = world.clutter.as_ref().map_or_else(String::new, |c| {
            format!(
                "\n  clutter: {} objects, placed by each scenario clear of its track",
                c.count
            )
        });
        Ok(format!(
            "{}\n{}{clutter}",
            world_summary(&world),
            built.summary()
        ))
    } else {
        let scenario = load_scenario(path)?;
        if site.is_some() && scenario.site.as_built.is_none() {
            return Err(invalid(
                path,
                "as_built",
                "None",
                "allowed with --site: an as-built room (as_built: None builds it exactly to \
                 plan, so it has no sites to draw; drop --site)",
            ));
        }
        let scenario = match site {
            Some(_) => scenario.rebuilt(with_site(scenario.site.as_built))?,
            None => scenario,
        };
        Ok(format!(
            "{}\n{}\n{}",
            scenario_summary(&scenario),
            scenario.site.summary(),
            parameters_summary(&scenario.parameters.settings, all)
        ))
    }
}

/// The parameters as `feel check` lists them: those not at their default (or, with `all`,
/// every one), one a line: field, value, origin.
fn parameters_summary(settings: &[Setting], all: bool) -> String {
    let set: Vec<&Setting> = settings
        .iter()
        .filter(|s| all || s.origin != Origin::Default)
        .collect();
    let changed = settings
        .iter()
        .filter(|s| s.origin != Origin::Default)
        .count();
    let mut out = if all {
        format!(
            "  parameters: all {} ({changed} from a file or the scenario):",
            settings.len()
        )
    } else if changed == 0 {
        format!(
            "  parameters: all {} at their defaults (`feel check --all` lists them)",
            settings.len()
        )
    } else {
        format!(
            "  parameters: {changed} of {} from a file or the scenario, the rest at their defaults (`--all` lists every one):",
            settings.len()
        )
    };
    let field_width = set.iter().map(|s| s.field.len()).max().unwrap_or(0);
    let value_width = set
        .iter()
        .map(|s| s.value.chars().count())
        .max()
        .unwrap_or(0);
    for s in set {
        let _ = write!(
            out,
            "\n    {:field_width$}  {:value_width$}  {}",
            s.field, s.value, s.origin
        );
    }
    out
}
