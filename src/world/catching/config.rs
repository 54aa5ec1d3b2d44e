//! The catching world's parameters (`worlds/catching.toml`) and scenarios
//! (`worlds/catching/<name>.toml`), as read from TOML.

use serde::Deserialize;

use super::CatchingWorld;
use crate::world::{WorldError, files};

/// World parameters (`worlds/catching.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldParams {
    /// General constants.
    pub world: General,
    /// The manipulator and its basket.
    pub arm: ArmParams,
    /// The visual system.
    pub vision: VisionParams,
    /// The ball.
    pub ball: BallParams,
}

/// General constants of the world.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct General {
    /// Gravitational acceleration, m/s².
    pub g: f64,
    /// Longest internal integration step, s.
    pub substep: f64,
}

/// The two-DoF arm and its basket.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmParams {
    /// Link lengths `[l1, l2]`, m.
    pub links: [f64; 2],
    /// Height of the line the basket moves along, relative to the shoulder, m.
    pub basket_z: f64,
    /// Base station `x`, where the basket starts and returns to, m.
    pub base_x: f64,
    /// Half width of the basket: the catch tolerance, m.
    pub catch_tolerance: f64,
    /// Time constant of the joint servos, s (0: joints follow instantly).
    pub servo_tau: f64,
}

/// The visual system.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisionParams {
    /// Catching region `[x_min, x_max]` along `x`, m.
    pub region: [f64; 2],
    /// Time after launch at which the ball is first detected, s.
    pub detection_latency: f64,
    /// Height above which the ball is out of view (and lost), m.
    pub view_top: f64,
    /// Standard deviation of the catch-point prediction noise, m.
    pub catch_point_noise: f64,
    /// Standard deviation of the time-to-impact noise, s.
    pub tim_noise: f64,
}

/// The ball.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallParams {
    /// Release height, m.
    pub release_z: f64,
    /// Floor height, where a missed ball leaves the world, m.
    pub floor_z: f64,
}

/// A scenario (`worlds/catching/<name>.toml`), after thesis sec. 3.5.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Scenario name (file stem).
    #[serde(skip)]
    pub name: String,
    /// One line on what happens.
    pub description: String,
    /// Release `x` of the ball, m.
    pub ball_x: f64,
    /// Suggested run length, s.
    pub duration: f64,
    /// Reflection straight up, if any.
    pub reflect: Option<Reflect>,
    /// Deviation of the catch point, if any.
    pub deviate: Option<Deviate>,
}

/// The ball is sent straight up.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reflect {
    /// Time of the reflection, s.
    pub at: f64,
    /// Upward speed after it, m/s.
    pub speed: f64,
}

/// The ball's catch point is shifted.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Deviate {
    /// Time of the deviation, s.
    pub at: f64,
    /// Shift of the catch point, m.
    pub shift: f64,
}

/// Build the world from the texts of a world file and a scenario file.
pub fn from_toml(
    world_src: &str,
    scenario_src: &str,
    scenario_name: &str,
    seed: u64,
) -> Result<CatchingWorld, WorldError> {
    let params: WorldParams = toml::from_str(world_src).map_err(|e| {
        WorldError::config(format!("world parameters: {}", files::toml_message(&e))).with_source(e)
    })?;
    let mut scenario: Scenario = toml::from_str(scenario_src).map_err(|e| {
        WorldError::config(format!(
            "scenario '{scenario_name}': {}",
            files::toml_message(&e)
        ))
        .with_source(e)
    })?;
    scenario.name = scenario_name.to_owned();
    CatchingWorld::new(params, scenario, seed)
}
