//! The worlds `--world NAME` can open.
//!
//! To add a world, add one entry to [`WORLDS`]: its name, a one-line description
//! and a constructor.

use std::path::Path;

use super::null::NullWorld;
use super::{World, WorldError};
use crate::plan::Plan;

/// How to open a world.
#[derive(Debug, Clone, Copy, Default)]
pub struct WorldArgs<'a> {
    /// A scenario: a shipped name or a path (for `null`: a TOML file of scripted
    /// sensor values).
    pub scenario: Option<&'a str>,
    /// A world file of the user's own instead of the shipped one.
    pub file: Option<&'a Path>,
    /// Seed of the world's own noise.
    pub seed: u64,
}

/// Builds a world for a plan.
pub type OpenFn = fn(&WorldArgs<'_>, &Plan) -> Result<Box<dyn World>, WorldError>;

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
        doc: "ball catching by a two-joint arm (thesis sec. 3.4); scenarios: deviate, reactivate, reflect, success (default), or a path",
        open: open_catching,
    },
    WorldEntry {
        name: "cora",
        doc: "the CoRA arm alone (robots/cora.toml, thesis sec. 4.1.3) on its simulated CAN bus: task-space or joint motors, joint and grip-point sensors; scenarios: a path (start pose, target); --robot and --can choose the robot and the bus",
        open: open_cora,
    },
    WorldEntry {
        name: "plane",
        doc: "ball on an inclined plane hit by a racket (thesis ch. 4); scenarios: campaign10, deviate, multi, reactivate, reflect, side, success, throw, or a path",
        open: open_plane,
    },
];

fn open_plane(a: &WorldArgs<'_>, _plan: &Plan) -> Result<Box<dyn World>, WorldError> {
    Ok(Box::new(super::plane::open_with(
        a.file, a.scenario, a.seed,
    )?))
}

fn open_cora(a: &WorldArgs<'_>, plan: &Plan) -> Result<Box<dyn World>, WorldError> {
    if a.file.is_some() {
        return Err(WorldError::usage(
            "the cora world has no world file: the robot file (--robot) describes it",
        ));
    }
    Ok(Box::new(super::cora::open_sim(a.scenario, plan)?))
}

fn open_catching(a: &WorldArgs<'_>, _plan: &Plan) -> Result<Box<dyn World>, WorldError> {
    Ok(Box::new(super::catching::open_with(
        a.file, a.scenario, a.seed,
    )?))
}

fn open_null(a: &WorldArgs<'_>, plan: &Plan) -> Result<Box<dyn World>, WorldError> {
    if a.file.is_some() {
        return Err(WorldError::usage(
            "the null world has no world file: its sensors are the architecture's",
        ));
    }
    Ok(Box::new(match a.scenario {
        None => NullWorld::new(plan),
        Some(path) => {
            let text = crate::files::read_text(
                std::path::Path::new(path),
                crate::files::MAX_TEXT_BYTES,
                "scenario files",
            )
            .map_err(|e| WorldError::config(format!("scenario: {e}")).with_source(e))?;
            NullWorld::with_scenario(plan, &text, path)?
        }
    }))
}

/// Names of all known worlds, comma-separated.
pub fn known_names() -> String {
    WORLDS.iter().map(|w| w.name).collect::<Vec<_>>().join(", ")
}

/// Open world `name` for `plan`.
pub fn open(name: &str, args: &WorldArgs<'_>, plan: &Plan) -> Result<Box<dyn World>, WorldError> {
    match WORLDS.iter().find(|w| w.name == name) {
        Some(w) => (w.open)(args, plan),
        None => Err(WorldError::unknown(format!(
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
        let none = WorldArgs::default();
        let e = open("robot", &none, &plan).err().expect("unknown");
        assert!(
            e.message.contains("unknown world `robot`") && e.message.contains("null"),
            "{e}"
        );
        assert_eq!(open("null", &none, &plan).expect("null").name(), "null");
        let missing = WorldArgs {
            scenario: Some("/nonexistent.toml"),
            ..none
        };
        assert!(open("null", &missing, &plan).is_err());
    }
}
