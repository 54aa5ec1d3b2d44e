//! Robot description files (`robots/cora.toml`): the arm's joints, limits, module
//! ids, bus, racket and plane, read with spans and checked with the same located
//! diagnostics as architecture files (`dfc check robots/cora.toml`).
//!
//! A file is a robot file when it has a `[robot]` table. Each section is read on its
//! own, so one bad value does not hide the others; then the numbers are checked
//! (module ids 1..=31 and distinct, limits ordered, the chain solvable by the closed
//! form of sec. 4.1.3, the declared workspace reachable within the limits). The JSON
//! Schema (`dfc schema --robot`, `schemas/robot.schema.json`) comes from the same
//! structs.

use std::ops::Range;
use std::path::Path;

use nalgebra::{Unit, Vector3};
use schemars::JsonSchema;
use serde::Deserialize;
use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use super::diag::{Code, Diagnostic, Diagnostics, FileId, did_you_mean, serde_diag, show};
use super::kinematics::{
    JOINTS, JointGeom, JointRange, Kinematics, PlanePose, RacketMount, TaskPose,
};
use super::powercube::ModuleId;

/// `[robot]`.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Name, e.g. `cora`.
    #[schemars(with = "String")]
    pub name: Spanned<String>,
    /// What the robot is.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[bus]`: the CAN bus.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BusSection {
    /// Bitrate, bit/s: 125000, 250000, 500000 or 1000000 (PowerCube SetBaud ids).
    #[schemars(with = "u32")]
    pub bitrate: Spanned<i64>,
}

/// One `[[joint]]`, trunk first, in chain order.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointSection {
    /// Name for messages, e.g. `trunk`, `shoulder-roll`.
    #[schemars(with = "String")]
    pub name: Spanned<String>,
    /// Bus address of the joint's PowerCube module, 1..=31.
    #[schemars(with = "u8")]
    pub module: Spanned<i64>,
    /// A point on the axis in the initial configuration, m (robot frame).
    #[schemars(with = "[f64; 3]")]
    pub position: Spanned<[f64; 3]>,
    /// Axis direction (normalised when read).
    #[schemars(with = "[f64; 3]")]
    pub axis: Spanned<[f64; 3]>,
    /// Lower position limit, rad.
    #[schemars(with = "f64")]
    pub min: Spanned<f64>,
    /// Upper position limit, rad.
    #[schemars(with = "f64")]
    pub max: Spanned<f64>,
    /// Velocity limit, rad/s.
    #[schemars(with = "f64")]
    pub velocity: Spanned<f64>,
    /// Acceleration limit, rad/s².
    #[schemars(with = "f64")]
    pub acceleration: Spanned<f64>,
    /// Largest following error (set-point minus position) before the module trips
    /// TOW_ERROR and halts: its MaxDeltaPos, rad. Default 0.1.
    #[serde(default)]
    #[schemars(with = "Option<f64>")]
    pub following_error: Option<Spanned<f64>>,
    /// Time constant of the module's servo following its motion profile (a
    /// first-order lag), s. Default 0.004.
    #[serde(default)]
    #[schemars(with = "Option<f64>")]
    pub servo_lag: Option<Spanned<f64>>,
    /// Encoder resolution: the step of the positions the module reports, rad.
    /// Default 1e-4.
    #[serde(default)]
    #[schemars(with = "Option<f64>")]
    pub encoder: Option<Spanned<f64>>,
    /// Notes.
    #[serde(default)]
    pub doc: Option<String>,
}

/// `[tool]`: the grip point.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ToolSection {
    /// Grip point in the initial configuration, m (the end effector of the
    /// description).
    #[schemars(with = "[f64; 3]")]
    pub grip: Spanned<[f64; 3]>,
}

/// `[racket]`: the racket the gripper holds.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RacketSection {
    /// Diameter, m (sec. 4.1: 10.5 cm).
    #[schemars(with = "f64")]
    pub diameter: Spanned<f64>,
    /// Racket centre in the gripper frame (x along the hand, y along r_g, z = x × y),
    /// m.
    #[schemars(with = "[f64; 3]")]
    pub offset: Spanned<[f64; 3]>,
    /// Height of the racket centre above the plane surface, m.
    #[schemars(with = "f64")]
    pub height: Spanned<f64>,
}

/// A range `[lo, hi]`.
pub type Interval = [f64; 2];

/// The part of the plane the arm must reach (checked by `dfc check`).
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceSection {
    /// Racket centre x range in the plane frame, m.
    pub x: Interval,
    /// Racket centre y range in the plane frame, m.
    pub y: Interval,
    /// Racket normal azimuth range, degrees.
    pub phi_deg: Interval,
}

/// `[plane]`: the inclined plane's pose in the robot frame.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlaneSection {
    /// Origin of the plane frame (centre of the hitting line, on the surface), m.
    #[schemars(with = "[f64; 3]")]
    pub origin: Spanned<[f64; 3]>,
    /// Turn of the plane frame about the robot's z axis, degrees.
    #[schemars(with = "f64")]
    pub yaw_deg: Spanned<f64>,
    /// Inclination α, degrees; when absent, the plane world's.
    #[serde(default)]
    #[schemars(with = "Option<f64>")]
    pub inclination_deg: Option<Spanned<f64>>,
    /// The region the racket must reach.
    #[serde(default)]
    #[schemars(with = "Option<WorkspaceSection>")]
    pub workspace: Option<Spanned<WorkspaceSection>>,
}

/// `[ik]`: the task constraints of sec. 4.1.3.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct IkSection {
    /// Elbow angle β on the redundancy circle (4.17), degrees (102.5 in the task).
    #[schemars(with = "f64")]
    pub beta_deg: Spanned<f64>,
    /// Hand elevation ϑ_eef (4.18), degrees (0 in the task).
    #[schemars(with = "f64")]
    pub elevation_deg: Spanned<f64>,
}

/// `[link]`: how the link drives the bus (all optional).
#[derive(Debug, Clone, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkSection {
    /// Wait for the acknowledges of one control period at most this long, s.
    #[schemars(with = "Option<f64>")]
    pub ack_timeout: Option<Spanned<f64>>,
    /// Wait for the answer to a start-up command at most this long, s.
    #[schemars(with = "Option<f64>")]
    pub command_timeout: Option<Spanned<f64>>,
    /// Step time = min(dt, 50 ms) + this, s.
    #[schemars(with = "Option<f64>")]
    pub step_horizon: Option<Spanned<f64>>,
    /// Give up homing after this long, s.
    #[schemars(with = "Option<f64>")]
    pub homing_timeout: Option<Spanned<f64>>,
    /// Poll CubeState this often while homing, s.
    #[schemars(with = "Option<f64>")]
    pub homing_poll: Option<Spanned<f64>>,
    /// Reset each module up to this many times.
    #[schemars(with = "Option<u32>")]
    pub reset_tries: Option<Spanned<i64>>,
    /// Move to the start pose at this fraction of the velocity limits.
    #[schemars(with = "Option<f64>")]
    pub approach_speed: Option<Spanned<f64>>,
    /// The start pose is reached within this, rad.
    #[schemars(with = "Option<f64>")]
    pub approach_tolerance: Option<Spanned<f64>>,
    /// Set the modules' SYNC_MOTION bit so all joints start on the broadcast.
    #[serde(default)]
    pub sync_motion: Option<bool>,
    /// Write the file's position limits to modules whose own are wider.
    #[serde(default)]
    pub write_limits: Option<bool>,
    /// In real time, a control period longer than (1 + this) · dt is a missed
    /// deadline (a fault).
    #[schemars(with = "Option<f64>")]
    pub deadline_slack: Option<Spanned<f64>>,
}

/// A robot description file (`robots/*.toml`): joints, limits, modules, bus, racket
/// and plane.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "dfc robot description")]
pub struct RobotFile {
    /// The robot.
    pub robot: RobotSection,
    /// The CAN bus.
    pub bus: BusSection,
    /// The joints, trunk first.
    pub joint: Vec<JointSection>,
    /// The grip point.
    pub tool: ToolSection,
    /// The racket.
    pub racket: RacketSection,
    /// The plane.
    pub plane: PlaneSection,
    /// Task constraints of the inverse kinematics.
    pub ik: IkSection,
    /// How the link drives the bus.
    #[serde(default)]
    pub link: Option<LinkSection>,
}

/// The JSON Schema of robot files, pretty-printed.
pub fn json_schema() -> String {
    let schema = schemars::schema_for!(RobotFile);
    let mut s = serde_json::to_string_pretty(&schema).unwrap_or_default();
    s.push('\n');
    s
}

const SECTIONS: [&str; 8] = [
    "robot", "bus", "joint", "tool", "racket", "plane", "ik", "link",
];

/// One joint, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Name.
    pub name: String,
    /// Its module.
    pub module: ModuleId,
    /// Lower limit, rad.
    pub min: f64,
    /// Upper limit, rad.
    pub max: f64,
    /// Velocity limit, rad/s.
    pub velocity: f64,
    /// Acceleration limit, rad/s².
    pub acceleration: f64,
    /// Following-error limit (MaxDeltaPos), rad.
    pub following_error: f64,
    /// Servo lag time constant, s.
    pub servo_lag: f64,
    /// Encoder resolution, rad.
    pub encoder: f64,
}

/// Default following-error limit, rad (choice).
pub const DEFAULT_FOLLOWING_ERROR: f64 = 0.1;
/// Default servo lag, s (choice).
pub const DEFAULT_SERVO_LAG: f64 = 0.004;
/// Default encoder resolution, rad (choice).
pub const DEFAULT_ENCODER: f64 = 1e-4;

/// Link settings with defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkParams {
    /// s.
    pub ack_timeout: f64,
    /// s.
    pub command_timeout: f64,
    /// s.
    pub step_horizon: f64,
    /// s.
    pub homing_timeout: f64,
    /// s.
    pub homing_poll: f64,
    /// Count.
    pub reset_tries: u32,
    /// Fraction of the velocity limits.
    pub approach_speed: f64,
    /// rad.
    pub approach_tolerance: f64,
    /// Use SYNC_MOTION.
    pub sync_motion: bool,
    /// Write tighter limits to the modules.
    pub write_limits: bool,
    /// Fraction of a period.
    pub deadline_slack: f64,
}

impl Default for LinkParams {
    fn default() -> Self {
        Self {
            ack_timeout: 0.01,
            command_timeout: 0.05,
            step_horizon: 0.01,
            homing_timeout: 15.0,
            homing_poll: 0.1,
            reset_tries: 3,
            approach_speed: 0.2,
            approach_tolerance: 0.01,
            sync_motion: true,
            write_limits: true,
            deadline_slack: 0.5,
        }
    }
}

/// A checked robot description.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Name.
    pub name: String,
    /// Where it was read from.
    pub path: String,
    /// Bus bitrate, bit/s.
    pub bitrate: u32,
    /// The joints, trunk first.
    pub joints: Vec<Joint>,
    /// Kinematics with limits, racket and plane.
    pub kinematics: Kinematics,
    /// Whether the file fixes the plane inclination (else the world's applies).
    pub inclination_given: bool,
    /// Racket diameter, m.
    pub racket_diameter: f64,
    /// Link settings.
    pub link: LinkParams,
}

impl Robot {
    /// Read and check a robot file; the error is the rendered diagnostics.
    pub fn load(path: &Path) -> Result<Self, String> {
        let (robot, diags) = check_file(path);
        robot.ok_or_else(|| diags.render())
    }

    /// The same robot on a plane inclined by `alpha` rad (used when the file leaves
    /// the inclination to the world).
    pub fn with_inclination(mut self, alpha: f64) -> Self {
        self.kinematics.plane.inclination = alpha;
        self
    }
}

/// The shipped CoRA description (`robots/cora.toml`, compiled into the binary).
pub const CORA: &str = include_str!("../../robots/cora.toml");

impl Robot {
    /// A robot by name or path: `cora` is the shipped description, anything else
    /// a robot file; the error is the rendered diagnostics.
    pub fn open(name_or_path: &str) -> Result<Self, String> {
        if name_or_path == "cora" {
            let (robot, diags) = check_source("shipped:robots/cora.toml", CORA.to_owned());
            robot.ok_or_else(|| diags.render())
        } else {
            Robot::load(Path::new(name_or_path))
        }
    }
}

/// Whether `text` is a robot file: it has a `[robot]` table.
pub fn is_robot_text(text: &str) -> bool {
    text.lines().any(|l| {
        let l = l.trim();
        l == "[robot]" || l.starts_with("[robot]") && l[7..].trim_start().starts_with('#')
    })
}

/// A robot file's text: a regular file of bounded size (`crate::files`).
fn read_text(path: &Path) -> Result<String, crate::files::FileError> {
    crate::files::read_text(path, crate::files::MAX_TEXT_BYTES, "robot files")
}

/// Whether the file at `path` is a robot file (false when it cannot be read).
pub fn is_robot_file(path: &Path) -> bool {
    read_text(path).is_ok_and(|t| is_robot_text(&t))
}

/// Read and check a robot file: the robot when there is no error, and every
/// diagnostic.
pub fn check_file(path: &Path) -> (Option<Robot>, Diagnostics) {
    match read_text(path) {
        Ok(text) => check_source(&path.display().to_string(), text),
        Err(e) => {
            let mut d = Diagnostics::default();
            d.items.push(
                Diagnostic::error(Code::Io, e.to_string())
                    .hint("give the path of a robot .toml file"),
            );
            (None, d)
        }
    }
}

/// Like [`check_file`] for text in memory (`path` names it in messages).
pub fn check_source(path: &str, text: String) -> (Option<Robot>, Diagnostics) {
    let mut diags = Diagnostics::default();
    let file = diags.sources.add(path.to_string(), text.clone());
    let mut items = Vec::new();
    let robot = read(file, path, &text, &mut items);
    diags.items = items;
    diags.sort();
    let robot = robot.filter(|_| !diags.has_errors());
    (robot, diags)
}

#[derive(Default)]
struct Sections {
    robot: Option<RobotSection>,
    bus: Option<BusSection>,
    joints: Vec<JointSection>,
    joints_span: Option<Range<usize>>,
    joint_errors: bool,
    tool: Option<ToolSection>,
    racket: Option<RacketSection>,
    plane: Option<PlaneSection>,
    ik: Option<IkSection>,
    link: Option<LinkSection>,
}

fn de<T: DeserializeOwned>(
    file: FileId,
    value: Spanned<DeValue<'_>>,
    out: &mut Vec<Diagnostic>,
) -> Option<T> {
    let span = value.span();
    match T::deserialize(ValueDeserializer::from(value)) {
        Ok(v) => Some(v),
        Err(e) => {
            out.push(serde_diag(file, e.span().unwrap_or(span), e.message()));
            None
        }
    }
}

fn read(file: FileId, path: &str, text: &str, out: &mut Vec<Diagnostic>) -> Option<Robot> {
    if text.trim().is_empty() {
        out.push(
            Diagnostic::error(Code::EmptyFile, "the file is empty")
                .at(file, 0..0, "nothing here")
                .hint("a robot file starts with [robot] name = \"...\""),
        );
        return None;
    }
    let (root, errors) = DeTable::parse_recoverable(text);
    if !errors.is_empty() {
        for e in errors {
            out.push(
                Diagnostic::error(
                    Code::TomlSyntax,
                    format!(
                        "TOML syntax: {}",
                        e.message().lines().next().unwrap_or("").trim()
                    ),
                )
                .at(file, e.span().unwrap_or(0..0), "here")
                .hint("see https://toml.io for the syntax"),
            );
        }
        return None;
    }
    let mut s = Sections::default();
    for (key, value) in root.into_inner() {
        let key_span = key.span();
        let name = key.into_inner();
        match name.as_ref() {
            "robot" => s.robot = de(file, value, out),
            "bus" => s.bus = de(file, value, out),
            "tool" => s.tool = de(file, value, out),
            "racket" => s.racket = de(file, value, out),
            "plane" => s.plane = de(file, value, out),
            "ik" => s.ik = de(file, value, out),
            "link" => s.link = de(file, value, out),
            "joint" => {
                s.joints_span = Some(key_span.clone());
                let span = value.span();
                match value.into_inner() {
                    DeValue::Array(arr) => {
                        for v in arr {
                            match de(file, v, out) {
                                Some(j) => s.joints.push(j),
                                None => s.joint_errors = true,
                            }
                        }
                    }
                    _ => {
                        s.joint_errors = true;
                        out.push(
                            Diagnostic::error(
                                Code::TypeMismatch,
                                "'joint' must be an array of tables",
                            )
                            .at(file, span, "not an array")
                            .hint("write each joint as [[joint]], trunk first"),
                        );
                    }
                }
            }
            other => {
                let d = Diagnostic::error(
                    Code::UnknownSection,
                    format!("unknown section '{other}' in a robot file"),
                )
                .at(file, key_span, "not a section of robot files");
                out.push(match did_you_mean(other, SECTIONS) {
                    Some(x) => d.hint(format!("did you mean '{x}'?")),
                    None => d.hint(format!("sections are: {}", SECTIONS.join(", "))),
                });
            }
        }
    }
    let missing = |name: &str, out: &mut Vec<Diagnostic>| {
        out.push(
            Diagnostic::error(Code::MissingSection, format!("missing section [{name}]"))
                .at(file, 0..0, "in this file")
                .hint(format!("add [{name}] (see robots/cora.toml)")),
        );
    };
    let mut complete = true;
    for (present, name) in [
        (s.robot.is_some(), "robot"),
        (s.bus.is_some(), "bus"),
        (s.tool.is_some(), "tool"),
        (s.racket.is_some(), "racket"),
        (s.plane.is_some(), "plane"),
        (s.ik.is_some(), "ik"),
    ] {
        if !present {
            complete = false;
            // A section present but unreadable was reported already.
            if !text
                .lines()
                .any(|l| l.trim_start().starts_with(&format!("[{name}]")))
            {
                missing(name, out);
            }
        }
    }
    if s.joints_span.is_none() {
        missing("[joint]", out);
        complete = false;
    }
    let checked = Checker { file, out }.check(&s);
    if !complete {
        return None;
    }
    let (bitrate, joints, link) = checked?;
    let (Some(robot), Some(tool), Some(racket), Some(plane), Some(ik)) =
        (s.robot, s.tool, s.racket, s.plane, s.ik)
    else {
        return None;
    };
    let geoms: Vec<JointGeom> = s
        .joints
        .iter()
        .map(|j| JointGeom {
            position: Vector3::from(*j.position.get_ref()),
            axis: Unit::new_normalize(Vector3::from(*j.axis.get_ref())),
        })
        .collect();
    let ranges: Vec<JointRange> = joints
        .iter()
        .map(|j| JointRange {
            min: j.min,
            max: j.max,
            module: j.module.get(),
        })
        .collect();
    let (Ok(geoms), Ok(ranges)) = (
        <[JointGeom; JOINTS]>::try_from(geoms),
        <[JointRange; JOINTS]>::try_from(ranges),
    ) else {
        return None;
    };
    let kin = Kinematics::new(
        geoms,
        Vector3::from(*tool.grip.get_ref()),
        ranges,
        RacketMount {
            offset: Vector3::from(*racket.offset.get_ref()),
            height: *racket.height.get_ref(),
        },
        PlanePose {
            origin: Vector3::from(*plane.origin.get_ref()),
            yaw: plane.yaw_deg.get_ref().to_radians(),
            inclination: plane
                .inclination_deg
                .as_ref()
                .map_or(0.0, |a| a.get_ref().to_radians()),
        },
        ik.beta_deg.get_ref().to_radians(),
        ik.elevation_deg.get_ref().to_radians(),
    );
    let kin = match kin {
        Ok(k) => k,
        Err(e) => {
            let span = if e.joint < JOINTS {
                let j = &s.joints[e.joint];
                if e.message.contains("axis") {
                    j.axis.span()
                } else {
                    j.position.span()
                }
            } else {
                tool.grip.span()
            };
            out.push(
                Diagnostic::error(Code::RobotStructure, e.message.clone())
                    .at(file, span, "here")
                    .hint("CoRA's joints lie on one line along x in the initial configuration (robots/cora.toml)"),
            );
            return None;
        }
    };
    if let Some(ws) = &plane.workspace {
        Checker { file, out }.workspace(&kin, ws, plane.inclination_deg.is_some());
    }
    Some(Robot {
        name: robot.name.into_inner(),
        path: path.to_string(),
        bitrate,
        joints,
        kinematics: kin,
        inclination_given: plane.inclination_deg.is_some(),
        racket_diameter: *racket.diameter.get_ref(),
        link,
    })
}

struct Checker<'a> {
    file: FileId,
    out: &'a mut Vec<Diagnostic>,
}

impl Checker<'_> {
    fn err(&mut self, code: Code, span: Range<usize>, msg: String, label: &str, hint: &str) {
        self.out.push(
            Diagnostic::error(code, msg)
                .at(self.file, span, label)
                .hint(hint),
        );
    }

    fn positive(&mut self, v: &Spanned<f64>, what: &str, unit: &str) -> bool {
        let x = *v.get_ref();
        if x.is_finite() && x > 0.0 {
            return true;
        }
        self.err(
            Code::RobotValue,
            v.span(),
            format!(
                "{what} must be a positive number of {unit}, got {}",
                show(x)
            ),
            "here",
            &format!("write {what} in {unit} (SI units)"),
        );
        false
    }

    /// A limit the link writes or reads as a PowerCube f32 parameter: it must
    /// survive the f32 encoding (finite and not rounded to zero).
    fn f32_encodable(&mut self, v: &Spanned<f64>, what: &str, param: &str) -> bool {
        let x = *v.get_ref();
        let f = x as f32;
        if f.is_finite() && f > 0.0 {
            return true;
        }
        self.err(
            Code::RobotValue,
            v.span(),
            format!(
                "{what} {} does not fit the PowerCube's f32 {param} (it encodes {f})",
                show(x)
            ),
            "beyond what the protocol can carry",
            &format!(
                "{param} is an IEEE-754 f32 on the wire: keep it between about 1e-38 and 3.4e38"
            ),
        );
        false
    }

    /// The module keys: following error, servo lag, encoder resolution (defaults
    /// filled in), checked on their own and against each other.
    fn dynamics(&mut self, j: &JointSection, (lo, hi): (f64, f64)) -> Option<(f64, f64, f64)> {
        let name = j.name.get_ref().clone();
        let key = |s: &mut Self, v: &Option<Spanned<f64>>, what: &str, unit: &str, d: f64| match v {
            None => Some(d),
            Some(v) => s.positive(v, what, unit).then(|| *v.get_ref()),
        };
        let fe = key(
            self,
            &j.following_error,
            "following_error",
            "rad",
            DEFAULT_FOLLOWING_ERROR,
        );
        let lag = key(self, &j.servo_lag, "servo_lag", "s", DEFAULT_SERVO_LAG);
        let enc = key(self, &j.encoder, "encoder", "rad", DEFAULT_ENCODER);
        let (fe, lag, enc) = (fe?, lag?, enc?);
        let span = |v: &Option<Spanned<f64>>| v.as_ref().map(Spanned::span);
        let vel = *j.velocity.get_ref();
        // At its own top speed a first-order servo lags by velocity × lag.
        if vel.is_finite() && vel * lag >= fe {
            let at = span(&j.following_error)
                .or(span(&j.servo_lag))
                .unwrap_or(j.velocity.span());
            self.err(
                Code::RobotLimits,
                at,
                format!(
                    "joint '{name}' would trip its following error at its own velocity limit: {vel} rad/s × servo lag {lag} s = {:.4} rad ≥ following_error {fe} rad",
                    vel * lag
                ),
                "here",
                "the following-error limit must exceed velocity × servo_lag (the lag at full speed)",
            );
            return None;
        }
        if enc >= fe {
            self.err(
                Code::RobotLimits,
                span(&j.encoder).unwrap_or(j.velocity.span()),
                format!("joint '{name}': encoder resolution {enc} rad is not below the following error {fe} rad"),
                "here",
                "the encoder must resolve the following error it is to detect",
            );
            return None;
        }
        // PosCount is an i32 count of encoder steps.
        let ticks = lo.abs().max(hi.abs()) / enc;
        if lo.is_finite() && hi.is_finite() && ticks > f64::from(i32::MAX) {
            self.err(
                Code::RobotLimits,
                span(&j.encoder).unwrap_or(j.max.span()),
                format!(
                    "joint '{name}': {ticks:.3e} encoder steps to its limit do not fit the PowerCube's i32 PosCount"
                ),
                "here",
                "a coarser encoder resolution, or narrower position limits",
            );
            return None;
        }
        Some((fe, lag, enc))
    }

    fn finite3(&mut self, v: &Spanned<[f64; 3]>, what: &str) -> bool {
        if v.get_ref().iter().all(|x| x.is_finite()) {
            return true;
        }
        self.err(
            Code::RobotValue,
            v.span(),
            format!("{what} must be three finite numbers"),
            "here",
            "write [x, y, z] in metres",
        );
        false
    }

    /// Everything that can be checked value by value.
    fn check(mut self, s: &Sections) -> Option<(u32, Vec<Joint>, LinkParams)> {
        let start = self.out.iter().filter(|d| d.is_error()).count();
        let mut bitrate = 0;
        if let Some(b) = &s.bus {
            let v = *b.bitrate.get_ref();
            match u32::try_from(v)
                .ok()
                .filter(|&v| super::powercube::Baud::from_bits_per_second(v).is_some())
            {
                Some(v) => bitrate = v,
                None => self.err(
                    Code::RobotBitrate,
                    b.bitrate.span(),
                    format!("PowerCube modules cannot run the bus at {v} bit/s"),
                    "not a PowerCube bitrate",
                    "use 125000, 250000, 500000 or 1000000 (CoRA: 1000000, cedar's \"ESD:1,1000\")",
                ),
            }
        }
        if let Some(span) = &s.joints_span
            && !s.joint_errors
            && s.joints.len() != JOINTS
        {
            self.err(
                Code::RobotJointCount,
                span.clone(),
                format!(
                    "CoRA has {JOINTS} joints (trunk + 7), this file lists {}",
                    s.joints.len()
                ),
                "here",
                "list the trunk and the seven arm joints as [[joint]] tables, trunk first",
            );
        }
        let mut joints = Vec::new();
        let mut seen: Vec<(u8, Range<usize>, String)> = Vec::new();
        for j in &s.joints {
            let m = *j.module.get_ref();
            let module = u8::try_from(m).ok().and_then(ModuleId::new);
            match module {
                None => self.err(
                    Code::RobotModuleId,
                    j.module.span(),
                    format!("module id {m} is outside 1..=31"),
                    "not a PowerCube address",
                    "PowerCube modules answer on addresses 1 to 31",
                ),
                Some(id) => {
                    if let Some((_, first, name)) = seen.iter().find(|(x, ..)| *x == id.get()) {
                        self.out.push(
                            Diagnostic::error(
                                Code::RobotDuplicateModule,
                                format!("module {m} drives two joints ('{name}' and '{}')", j.name.get_ref()),
                            )
                            .at(self.file, j.module.span(), "second use")
                            .related(self.file, first.clone(), "first use")
                            .hint("every joint has its own module; check the module map (cedar: [3,4,5,6,15,21,7,8])"),
                        );
                    } else {
                        seen.push((id.get(), j.module.span(), j.name.get_ref().clone()));
                    }
                }
            }
            self.finite3(&j.position, "position");
            let axis_ok = self.finite3(&j.axis, "axis");
            if axis_ok && Vector3::from(*j.axis.get_ref()).norm() < 1e-12 {
                self.err(
                    Code::RobotValue,
                    j.axis.span(),
                    "the axis is the zero vector".into(),
                    "here",
                    "write the axis direction, e.g. [0.0, 0.0, 1.0] for z",
                );
            }
            let (lo, hi) = (*j.min.get_ref(), *j.max.get_ref());
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                self.out.push(
                    Diagnostic::error(
                        Code::RobotLimits,
                        format!(
                            "joint '{}': min {lo} rad must be below max {hi} rad",
                            j.name.get_ref()
                        ),
                    )
                    .at(self.file, j.min.span(), "min")
                    .related(self.file, j.max.span(), "max")
                    .hint("position limits are in radians, min < max"),
                );
            } else if hi - lo > 2.0 * std::f64::consts::TAU {
                self.err(
                    Code::RobotLimits,
                    j.max.span(),
                    format!(
                        "joint '{}' spans {:.2} rad, more than two turns",
                        j.name.get_ref(),
                        hi - lo
                    ),
                    "here",
                    "position limits are in radians, not degrees",
                );
            }
            let v = self.positive(&j.velocity, "velocity", "rad/s")
                && self.f32_encodable(&j.velocity, "velocity", "MaxVel");
            let a = self.positive(&j.acceleration, "acceleration", "rad/s²")
                && self.f32_encodable(&j.acceleration, "acceleration", "MaxAcc");
            let dynamics = self.dynamics(j, (lo, hi));
            if let (Some(module), true, true, Some((following_error, servo_lag, encoder))) =
                (module, v, a, dynamics)
            {
                joints.push(Joint {
                    name: j.name.get_ref().clone(),
                    module,
                    min: lo,
                    max: hi,
                    velocity: *j.velocity.get_ref(),
                    acceleration: *j.acceleration.get_ref(),
                    following_error,
                    servo_lag,
                    encoder,
                });
            }
        }
        if let Some(t) = &s.tool {
            self.finite3(&t.grip, "grip");
        }
        if let Some(r) = &s.racket {
            self.positive(&r.diameter, "diameter", "m");
            self.finite3(&r.offset, "offset");
            let h = *r.height.get_ref();
            if !h.is_finite() || h < 0.0 {
                self.err(
                    Code::RobotValue,
                    r.height.span(),
                    format!(
                        "the racket height above the plane must be ≥ 0 m, got {}",
                        show(h)
                    ),
                    "here",
                    "the racket centre sits this far above the surface (the ball radius, 0.03 m)",
                );
            }
        }
        if let Some(p) = &s.plane {
            self.finite3(&p.origin, "origin");
            if !p.yaw_deg.get_ref().is_finite() {
                self.err(
                    Code::RobotValue,
                    p.yaw_deg.span(),
                    "yaw_deg is not finite".into(),
                    "here",
                    "a number of degrees",
                );
            }
            if let Some(a) = &p.inclination_deg {
                let v = *a.get_ref();
                if !(v.is_finite() && (0.0..60.0).contains(&v)) {
                    self.err(
                        Code::RobotValue,
                        a.span(),
                        format!("inclination {}° is outside [0°, 60°)", show(v)),
                        "here",
                        "the thesis's planes are inclined 2–10°",
                    );
                }
            }
        }
        if let Some(ik) = &s.ik {
            if !ik.beta_deg.get_ref().is_finite() {
                self.err(
                    Code::RobotValue,
                    ik.beta_deg.span(),
                    "beta_deg is not finite".into(),
                    "here",
                    "102.5 in the task (sec. 4.1.3)",
                );
            }
            let e = *ik.elevation_deg.get_ref();
            if !(e.is_finite() && e.abs() < 89.0) {
                self.err(
                    Code::RobotValue,
                    ik.elevation_deg.span(),
                    format!("elevation {}° must lie within ±89°", show(e)),
                    "here",
                    "0 in the task (sec. 4.1.3): the hand parallel to the plane",
                );
            }
        }
        let link = self.link(s.link.as_ref());
        let errors = self.out.iter().filter(|d| d.is_error()).count();
        (errors == start && !s.joint_errors).then_some((bitrate, joints, link))
    }

    fn link(&mut self, l: Option<&LinkSection>) -> LinkParams {
        let mut p = LinkParams::default();
        let Some(l) = l else { return p };
        let pos = |v: &Option<Spanned<f64>>, what: &str, slot: &mut f64, this: &mut Self| {
            if let Some(v) = v
                && this.positive(v, what, "s")
            {
                *slot = *v.get_ref();
            }
        };
        pos(&l.ack_timeout, "ack_timeout", &mut p.ack_timeout, self);
        pos(
            &l.command_timeout,
            "command_timeout",
            &mut p.command_timeout,
            self,
        );
        pos(
            &l.homing_timeout,
            "homing_timeout",
            &mut p.homing_timeout,
            self,
        );
        pos(&l.homing_poll, "homing_poll", &mut p.homing_poll, self);
        if let Some(h) = &l.step_horizon {
            let v = *h.get_ref();
            if v.is_finite() && (0.0..=1.0).contains(&v) {
                p.step_horizon = v;
            } else {
                self.err(
                    Code::RobotValue,
                    h.span(),
                    format!("step_horizon {} s is outside [0, 1] s", show(v)),
                    "here",
                    "a few milliseconds beyond the control period (PowerCubeCtrl)",
                );
            }
        }
        if let Some(t) = &l.reset_tries {
            match u32::try_from(*t.get_ref()) {
                Ok(n) if (1..=100).contains(&n) => p.reset_tries = n,
                _ => self.err(
                    Code::RobotValue,
                    t.span(),
                    format!("reset_tries must be 1..=100, got {}", t.get_ref()),
                    "here",
                    "PowerCubeCtrl tries 3 times",
                ),
            }
        }
        for (v, slot, what) in [
            (&l.approach_speed, &mut p.approach_speed, "approach_speed"),
            (&l.deadline_slack, &mut p.deadline_slack, "deadline_slack"),
        ] {
            if let Some(v) = v {
                let x = *v.get_ref();
                if x.is_finite() && x > 0.0 && x <= 1.0 {
                    *slot = x;
                } else {
                    self.err(
                        Code::RobotValue,
                        v.span(),
                        format!("{what} must lie in (0, 1], got {}", show(x)),
                        "here",
                        "a fraction",
                    );
                }
            }
        }
        if let Some(v) = &l.approach_tolerance
            && self.positive(v, "approach_tolerance", "rad")
        {
            p.approach_tolerance = *v.get_ref();
        }
        if let Some(b) = l.sync_motion {
            p.sync_motion = b;
        }
        if let Some(b) = l.write_limits {
            p.write_limits = b;
        }
        p
    }

    /// Every point of a grid over the declared workspace must be reachable within
    /// the joint limits.
    fn workspace(&mut self, kin: &Kinematics, ws: &Spanned<WorkspaceSection>, fixed_alpha: bool) {
        let w = ws.get_ref();
        let ok = |r: &Interval| r.iter().all(|v| v.is_finite()) && r[0] <= r[1];
        if !(ok(&w.x) && ok(&w.y) && ok(&w.phi_deg)) {
            self.err(
                Code::RobotValue,
                ws.span(),
                "workspace ranges must be finite [lo, hi] with lo ≤ hi".into(),
                "here",
                "x and y in metres (plane frame), phi_deg in degrees",
            );
            return;
        }
        // Without an inclination the check runs on a level plane; the world's
        // inclination is checked again when the link opens.
        let _ = fixed_alpha;
        const N: usize = 7;
        let at = |r: &Interval, i: usize| r[0] + (r[1] - r[0]) * i as f64 / (N - 1) as f64;
        for ix in 0..N {
            for iy in 0..N {
                for ip in 0..N {
                    let t = TaskPose {
                        x: at(&w.x, ix),
                        y: at(&w.y, iy),
                        phi: at(&w.phi_deg, ip).to_radians(),
                    };
                    if let Err(e) = kin.ik(t, None) {
                        self.err(
                            Code::RobotWorkspace,
                            ws.span(),
                            format!(
                                "the arm cannot put the racket at x = {:.3} m, y = {:.3} m, phi = {:.1}° of the workspace: {e}",
                                t.x,
                                t.y,
                                t.phi.to_degrees()
                            ),
                            "this workspace",
                            "move [plane] origin, shrink the workspace, or widen the joint's limits",
                        );
                        return;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
