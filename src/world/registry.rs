//! The worlds `--world NAME` can open.
//!
//! To add a world, add one entry to [`WORLDS`]: its name, a one-line description
//! and a constructor.

use super::null::NullWorld;
use super::{World, WorldError};
use crate::plan::Plan;

/// Builds a world for a plan from an optional scenario (a world-specific string,
/// usually a file path) and a seed.
pub type OpenFn = fn(Option<&str>, u64, &Plan) -> Result<Box<dyn World>, WorldError>;

/// A world the command line knows.
pub struct WorldEntry {
    /// Name on the command line.
    pub name: &'static str,
    /// One line for `--help` and error messages.
    pub doc: &'static str,
    /// Constructor.
    pub open: OpenFn,
}

/// Every known world.
pub const WORLDS: &[WorldEntry] = &[
    WorldEntry {
        name: "null",
        doc: "exactly the architecture's sensors, constant or scripted by a scenario TOML file",
        open: open_null,
    },
    WorldEntry {
        name: "catching",
        doc: "ball catching on an inclined plane (thesis sec. 3.4); scenario: a name in worlds/catching/ or a path",
        open: open_catching,
    },
    WorldEntry {
        name: "plane",
        doc: "ball on an inclined plane hit by a racket (thesis ch. 4); scenario: a name in worlds/plane/ or a path",
        open: open_plane,
    },
];

fn open_plane(
    scenario: Option<&str>,
    seed: u64,
    _plan: &Plan,
) -> Result<Box<dyn World>, WorldError> {
    Ok(Box::new(super::plane::open(scenario, seed)?))
}

fn open_catching(
    scenario: Option<&str>,
    seed: u64,
    _plan: &Plan,
) -> Result<Box<dyn World>, WorldError> {
    Ok(Box::new(super::catching::open(scenario, seed)?))
}

fn open_null(
    scenario: Option<&str>,
    _seed: u64,
    plan: &Plan,
) -> Result<Box<dyn World>, WorldError> {
    Ok(Box::new(match scenario {
        None => NullWorld::new(plan),
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| WorldError::new(format!("cannot read scenario {path}: {e}")))?;
            NullWorld::with_scenario(plan, &text, path)?
        }
    }))
}

/// Names of all known worlds, comma-separated.
pub fn known_names() -> String {
    WORLDS.iter().map(|w| w.name).collect::<Vec<_>>().join(", ")
}

/// Open world `name` for `plan`.
pub fn open(
    name: &str,
    scenario: Option<&str>,
    seed: u64,
    plan: &Plan,
) -> Result<Box<dyn World>, WorldError> {
    match WORLDS.iter().find(|w| w.name == name) {
        Some(w) => (w.open)(scenario, seed, plan),
        None => Err(WorldError::new(format!(
            "unknown world `{name}` (known worlds: {})",
            known_names()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_world_lists_the_known_ones() {
        let plan = Plan::builder("p", 0.01).finish();
        let e = open("robot", None, 0, &plan).err().expect("unknown");
        assert!(
            e.message.contains("unknown world `robot`") && e.message.contains("null"),
            "{e}"
        );
        assert_eq!(open("null", None, 0, &plan).expect("null").name(), "null");
        assert!(open("null", Some("/nonexistent.toml"), 0, &plan).is_err());
    }
}
