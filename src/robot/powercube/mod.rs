//! The Amtec PowerCube (M5) CAN protocol as typed values: [`Message`] ⇄ [`CanFrame`].
//!
//! Every number lives in [`wire`]; this module maps them to enums so that the link
//! and the simulated modules never write a byte by hand. [`decode`] never panics: a
//! frame of the wrong length, with an unknown command, parameter or motion mode, or
//! on an identifier the protocol does not use is a [`DecodeError`]. A [`Session`]
//! additionally refuses replies from modules it never addressed.
//!
//! Payloads, all little-endian (inferred from the drivers' `memcpy`s; see
//! `docs/cora.md`, "not confirmed"):
//!
//! | frame | bytes |
//! |---|---|
//! | command | `0x0E0+id [code]` |
//! | set parameter | `0x0E0+id [08 par value…]` (1, 2 or 4 value bytes) |
//! | get parameter | `0x0C0+id [0A par]`, reply `0x0A0+id [0A par value…]` |
//! | motion | `0x0E0+id [0B mode args…]`; simple ack `[0B mode …]`, extended ack (…_ACK modes) `[0B mode pos:f32 state:u8 dio:u8]` |
//! | broadcast | `0x100 [code (baud)]`, never answered |

pub mod wire;

use std::fmt;

use super::can::CanFrame;

/// A module's bus address, 1..=31.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ModuleId(u8);

impl ModuleId {
    /// An address in 1..=31.
    pub fn new(id: u8) -> Option<Self> {
        (wire::MIN_MODULE..=wire::MAX_MODULE)
            .contains(&id)
            .then_some(Self(id))
    }
    /// Every address a scan asks, 1..=31.
    pub fn all() -> impl Iterator<Item = Self> {
        (wire::MIN_MODULE..=wire::MAX_MODULE).map(Self)
    }
    /// The number.
    pub fn get(self) -> u8 {
        self.0
    }
}

impl fmt::Display for ModuleId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// The value type of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// One byte.
    U8,
    /// Two bytes, unsigned.
    U16,
    /// Four bytes, unsigned.
    U32,
    /// Four bytes, signed.
    I32,
    /// IEEE-754 single.
    F32,
    /// Position f32, short state, dio (parameter 0x62).
    PosStateDio,
}

impl ValueKind {
    /// Bytes on the wire.
    pub fn size(self) -> usize {
        match self {
            Self::U8 => 1,
            Self::U16 => 2,
            Self::U32 | Self::I32 | Self::F32 => 4,
            Self::PosStateDio => 6,
        }
    }
}

macro_rules! params {
    ($($v:ident = $id:ident : $kind:ident, $w:literal, $doc:literal;)*) => {
        /// A parameter of SetExtended/GetExtended (§4 of the protocol notes).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Param {
            $(#[doc = $doc] $v,)*
        }
        impl Param {
            /// Every parameter.
            pub const ALL: &'static [Param] = &[$(Param::$v,)*];
            /// Its id.
            pub fn id(self) -> u8 {
                match self { $(Self::$v => wire::par::$id,)* }
            }
            /// The parameter with this id.
            pub fn from_id(id: u8) -> Option<Self> {
                match id { $(wire::par::$id => Some(Self::$v),)* _ => None }
            }
            /// Its value type.
            pub fn kind(self) -> ValueKind {
                match self { $(Self::$v => ValueKind::$kind,)* }
            }
            /// Whether the notes list it as writable.
            pub fn writable(self) -> bool {
                match self { $(Self::$v => $w,)* }
            }
        }
    };
}

params! {
    DefCubeSerial = DEF_CUBE_SERIAL: U32, false, "Serial number (u32).";
    DefConfig = DEF_CONFIG: U32, false, "Default configuration (u32).";
    DefVersion = DEF_VERSION: U16, false, "Firmware version (u16); the scan reads it.";
    DefAddress = DEF_ADDRESS: U8, false, "Bus address (u8).";
    DefCanBaud = DEF_CAN_BAUD: U8, true, "CAN baud id (u8).";
    PosCount = POS_COUNT: I32, false, "Position in encoder ticks (i32).";
    Dio = DIO: U32, true, "Digital inputs and outputs (u32).";
    CubeState = CUBE_STATE: U32, false, "State word (u32, see [`CubeState`]).";
    Config = CONFIG: U32, true, "Configuration word (u32, see [`ModuleConfig`]).";
    IncRatio = INC_RATIO: F32, true, "Increments per unit (f32).";
    ActPos = ACT_POS: F32, false, "Actual position, rad (f32).";
    DeltaPos = DELTA_POS: F32, false, "Following error, rad (f32).";
    MaxDeltaPos = MAX_DELTA_POS: F32, true, "Largest following error before TOW_ERROR, rad (f32).";
    ActVel = ACT_VEL: F32, false, "Actual velocity, rad/s (f32).";
    IPolVel = IPOL_VEL: F32, false, "Interpolated velocity, rad/s (f32).";
    MinPos = MIN_POS: F32, true, "Lower position limit, rad (f32).";
    MaxPos = MAX_POS: F32, true, "Upper position limit, rad (f32).";
    MaxVel = MAX_VEL: F32, true, "Velocity limit, rad/s (f32).";
    MaxAcc = MAX_ACC: F32, true, "Acceleration limit, rad/s² (f32).";
    MaxCur = MAX_CUR: F32, true, "Current limit, A (f32).";
    Cur = CUR: F32, false, "Motor current, A (f32).";
    TargetVel = TARGET_VEL: F32, true, "Ramp velocity, rad/s (f32, write only).";
    TargetAcc = TARGET_ACC: F32, true, "Ramp acceleration, rad/s² (f32, write only).";
    Setup = SETUP: U32, false, "Setup word (u32).";
    HomeOffset = HOME_OFFSET: F32, true, "Home offset, rad (f32).";
    PosStateDio = POS_STATE_DIO: PosStateDio, false, "Position, short state and dio in one reply.";
}

/// A parameter value as typed on the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// u8.
    U8(u8),
    /// u16.
    U16(u16),
    /// u32.
    U32(u32),
    /// i32.
    I32(i32),
    /// f32.
    F32(f32),
    /// Parameter 0x62.
    PosStateDio {
        /// Position, rad.
        pos: f32,
        /// Short state.
        state: ShortState,
        /// Digital I/O.
        dio: Dio,
    },
}

impl Value {
    /// Its type.
    pub fn kind(&self) -> ValueKind {
        match self {
            Self::U8(_) => ValueKind::U8,
            Self::U16(_) => ValueKind::U16,
            Self::U32(_) => ValueKind::U32,
            Self::I32(_) => ValueKind::I32,
            Self::F32(_) => ValueKind::F32,
            Self::PosStateDio { .. } => ValueKind::PosStateDio,
        }
    }

    /// The value as f64 (PosStateDio: its position).
    pub fn as_f64(&self) -> f64 {
        match *self {
            Self::U8(v) => f64::from(v),
            Self::U16(v) => f64::from(v),
            Self::U32(v) => f64::from(v),
            Self::I32(v) => f64::from(v),
            Self::F32(v) => f64::from(v),
            Self::PosStateDio { pos, .. } => f64::from(pos),
        }
    }

    /// The value as u32 when it is an unsigned integer.
    pub fn as_u32(&self) -> Option<u32> {
        match *self {
            Self::U8(v) => Some(u32::from(v)),
            Self::U16(v) => Some(u32::from(v)),
            Self::U32(v) => Some(v),
            _ => None,
        }
    }

    fn write(&self, out: &mut Vec<u8>) {
        match *self {
            Self::U8(v) => out.push(v),
            Self::U16(v) => out.extend(v.to_le_bytes()),
            Self::U32(v) => out.extend(v.to_le_bytes()),
            Self::I32(v) => out.extend(v.to_le_bytes()),
            Self::F32(v) => out.extend(v.to_le_bytes()),
            Self::PosStateDio { pos, state, dio } => {
                out.extend(pos.to_le_bytes());
                out.push(state.0);
                out.push(dio.0);
            }
        }
    }

    fn read(kind: ValueKind, b: &[u8]) -> Option<Self> {
        if b.len() != kind.size() {
            return None;
        }
        let b4 = || [b[0], b[1], b[2], b[3]];
        Some(match kind {
            ValueKind::U8 => Self::U8(b[0]),
            ValueKind::U16 => Self::U16(u16::from_le_bytes([b[0], b[1]])),
            ValueKind::U32 => Self::U32(u32::from_le_bytes(b4())),
            ValueKind::I32 => Self::I32(i32::from_le_bytes(b4())),
            ValueKind::F32 => Self::F32(f32::from_le_bytes(b4())),
            ValueKind::PosStateDio => Self::PosStateDio {
                pos: f32::from_le_bytes(b4()),
                state: ShortState(b[4]),
                dio: Dio(b[5]),
            },
        })
    }
}

/// A parameter with a value of its type (built by [`ParamValue::new`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamValue {
    param: Param,
    value: Value,
}

impl ParamValue {
    /// `None` when the value's type is not the parameter's.
    pub fn new(param: Param, value: Value) -> Option<Self> {
        (param.kind() == value.kind()).then_some(Self { param, value })
    }
    /// The parameter.
    pub fn param(&self) -> Param {
        self.param
    }
    /// The value.
    pub fn value(&self) -> Value {
        self.value
    }
}

macro_rules! bits {
    ($(#[$m:meta])* $name:ident($t:ty), $module:ident { $($flag:ident),* $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
        pub struct $name(pub $t);
        impl $name {
            $(
                #[doc = concat!("The `", stringify!($flag), "` bit.")]
                pub const $flag: $t = wire::$module::$flag;
            )*
            /// Whether every bit of `mask` is set.
            pub fn has(self, mask: $t) -> bool {
                self.0 & mask == mask
            }
            /// Names of the bits set, in bit order.
            pub fn names(self) -> Vec<&'static str> {
                let mut v = Vec::new();
                $(if self.0 & wire::$module::$flag != 0 { v.push(stringify!($flag)); })*
                v
            }
        }
        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                let n = self.names();
                if n.is_empty() { f.write_str("none") } else { f.write_str(&n.join("|")) }
            }
        }
    };
}

bits!(
    /// The CubeState word (parameter 0x27).
    CubeState(u32), state {
    ERROR, HOME_OK, HALTED, POWERFAULT, TOW_ERROR, COMM_ERROR, SWR, SW1, SW2,
    BRAKEACTIVE, CURLIMIT, MOTION, RAMP_ACC, RAMP_STEADY, RAMP_DEC, RAMP_END,
    INPROGRESS, FULLBUFFER, POW_VOLT_ERR, POW_FET_TEMP, POW_WDG_TEMP, POW_SHORTCUR,
    POW_HALLERR, POW_INTEGRALERR, CPU_OVERLOAD, BEYOND_HARD, BEYOND_SOFT, POW_SETUP_ERR,
});

bits!(
    /// The short state byte of an extended motion acknowledge.
    ShortState(u8), short {
    NOT_OK, SWR, SW1, SW2, MOTION, RAMP_END, INPROGRESS, FULLBUFFER,
});

bits!(
    /// The Config word (parameter 0x39).
    ModuleConfig(u32), config {
    WATCHDOG_ENABLE, SYNC_MOTION, DISABLE_ACK, DISABLE_ON_HALT,
});

impl CubeState {
    /// Bits that mean the module cannot move (errors of any kind).
    pub const FAULTS: u32 = wire::state::ERROR
        | wire::state::POWERFAULT
        | wire::state::TOW_ERROR
        | wire::state::COMM_ERROR
        | wire::state::POW_VOLT_ERR
        | wire::state::POW_FET_TEMP
        | wire::state::POW_WDG_TEMP
        | wire::state::POW_SHORTCUR
        | wire::state::POW_HALLERR
        | wire::state::POW_INTEGRALERR
        | wire::state::CPU_OVERLOAD
        | wire::state::BEYOND_HARD
        | wire::state::BEYOND_SOFT
        | wire::state::POW_SETUP_ERR;

    /// The short state the extended acknowledge carries for this state (§3).
    pub fn short(self) -> ShortState {
        let mut s = 0;
        if self.0 & wire::state::ERROR != 0
            || !self.has(wire::state::HOME_OK)
            || self.0 & wire::state::HALTED != 0
        {
            s |= wire::short::NOT_OK;
        }
        for (l, b) in [
            (wire::state::SWR, wire::short::SWR),
            (wire::state::SW1, wire::short::SW1),
            (wire::state::SW2, wire::short::SW2),
            (wire::state::MOTION, wire::short::MOTION),
            (wire::state::RAMP_END, wire::short::RAMP_END),
            (wire::state::INPROGRESS, wire::short::INPROGRESS),
            (wire::state::FULLBUFFER, wire::short::FULLBUFFER),
        ] {
            if self.0 & l != 0 {
                s |= b;
            }
        }
        ShortState(s)
    }
}

/// Digital I/O byte: inputs 0..3 in bits 0..3, outputs 0..3 in bits 4..7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Dio(pub u8);

impl Dio {
    /// Input `i` (0..3).
    pub fn input(self, i: u8) -> bool {
        i < 4 && self.0 & (1 << i) != 0
    }
    /// Output `i` (0..3).
    pub fn output(self, i: u8) -> bool {
        i < 4 && self.0 & (1 << (i + 4)) != 0
    }
}

/// CAN bitrate of the SetBaud broadcast.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Baud {
    /// 125 kbit/s.
    K125,
    /// 250 kbit/s.
    K250,
    /// 500 kbit/s.
    K500,
    /// 1000 kbit/s.
    M1,
}

impl Baud {
    /// Its id.
    pub fn id(self) -> u8 {
        match self {
            Self::K125 => wire::baud::B125K,
            Self::K250 => wire::baud::B250K,
            Self::K500 => wire::baud::B500K,
            Self::M1 => wire::baud::B1M,
        }
    }
    /// The baud with this id.
    pub fn from_id(id: u8) -> Option<Self> {
        match id {
            wire::baud::B125K => Some(Self::K125),
            wire::baud::B250K => Some(Self::K250),
            wire::baud::B500K => Some(Self::K500),
            wire::baud::B1M => Some(Self::M1),
            _ => None,
        }
    }
    /// The bitrate with this many bit/s.
    pub fn from_bits_per_second(b: u32) -> Option<Self> {
        match b {
            125_000 => Some(Self::K125),
            250_000 => Some(Self::K250),
            500_000 => Some(Self::K500),
            1_000_000 => Some(Self::M1),
            _ => None,
        }
    }
}

/// What a motion command moves by (the mode without the acknowledge choice).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MotionKind {
    /// Ramp to a position.
    FRamp,
    /// Step to a position in a time.
    FStep,
    /// Velocity.
    FVel,
    /// Current.
    FCur,
    /// Ramp, ticks.
    IRamp,
    /// Step, ticks.
    IStep,
    /// Velocity, ticks/s.
    IVel,
    /// Current, digits.
    ICur,
}

impl MotionKind {
    /// Every kind.
    pub const ALL: [MotionKind; 8] = [
        Self::FRamp,
        Self::FStep,
        Self::FVel,
        Self::FCur,
        Self::IRamp,
        Self::IStep,
        Self::IVel,
        Self::ICur,
    ];

    /// The mode id, with or without the extended acknowledge.
    pub fn mode(self, ack: bool) -> u8 {
        use wire::mode::*;
        match (self, ack) {
            (Self::FRamp, false) => FRAMP,
            (Self::FStep, false) => FSTEP,
            (Self::FVel, false) => FVEL,
            (Self::FCur, false) => FCUR,
            (Self::IRamp, false) => IRAMP,
            (Self::IStep, false) => ISTEP,
            (Self::IVel, false) => IVEL,
            (Self::ICur, false) => ICUR,
            (Self::FRamp, true) => FRAMP_ACK,
            (Self::FStep, true) => FSTEP_ACK,
            (Self::FVel, true) => FVEL_ACK,
            (Self::FCur, true) => FCUR_ACK,
            (Self::IRamp, true) => IRAMP_ACK,
            (Self::IStep, true) => ISTEP_ACK,
            (Self::IVel, true) => IVEL_ACK,
            (Self::ICur, true) => ICUR_ACK,
        }
    }

    /// Kind and acknowledge choice of a mode id.
    pub fn from_mode(mode: u8) -> Option<(Self, bool)> {
        Self::ALL.iter().find_map(|&k| {
            if k.mode(false) == mode {
                Some((k, false))
            } else if k.mode(true) == mode {
                Some((k, true))
            } else {
                None
            }
        })
    }

    /// Bytes after `[0B mode]`.
    fn args_len(self) -> usize {
        match self {
            Self::FStep | Self::IStep => 6,
            Self::ICur => 2,
            _ => 4,
        }
    }
}

/// A motion with its arguments (SI units: rad, rad/s, A; step time in ms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Ramp to `pos`, rad.
    FRamp {
        /// Target, rad.
        pos: f32,
    },
    /// Reach `pos` (rad) in `ms` milliseconds.
    FStep {
        /// Target, rad.
        pos: f32,
        /// Time, ms.
        ms: u16,
    },
    /// Move at `vel`, rad/s.
    FVel {
        /// Velocity, rad/s.
        vel: f32,
    },
    /// Drive `amps` of current.
    FCur {
        /// Current, A.
        amps: f32,
    },
    /// Ramp to `ticks`.
    IRamp {
        /// Target, ticks.
        ticks: i32,
    },
    /// Reach `ticks` in `ms`.
    IStep {
        /// Target, ticks.
        ticks: i32,
        /// Time, ms.
        ms: u16,
    },
    /// Move at `ticks` per second.
    IVel {
        /// Velocity, ticks/s.
        ticks: i32,
    },
    /// Drive `digits` of current.
    ICur {
        /// Current, digits.
        digits: i16,
    },
}

impl Motion {
    /// Its kind.
    pub fn kind(&self) -> MotionKind {
        match self {
            Self::FRamp { .. } => MotionKind::FRamp,
            Self::FStep { .. } => MotionKind::FStep,
            Self::FVel { .. } => MotionKind::FVel,
            Self::FCur { .. } => MotionKind::FCur,
            Self::IRamp { .. } => MotionKind::IRamp,
            Self::IStep { .. } => MotionKind::IStep,
            Self::IVel { .. } => MotionKind::IVel,
            Self::ICur { .. } => MotionKind::ICur,
        }
    }

    fn write(&self, out: &mut Vec<u8>) {
        match *self {
            Self::FRamp { pos } => out.extend(pos.to_le_bytes()),
            Self::FStep { pos, ms } => {
                out.extend(pos.to_le_bytes());
                out.extend(ms.to_le_bytes());
            }
            Self::FVel { vel } => out.extend(vel.to_le_bytes()),
            Self::FCur { amps } => out.extend(amps.to_le_bytes()),
            Self::IRamp { ticks } | Self::IVel { ticks } => out.extend(ticks.to_le_bytes()),
            Self::IStep { ticks, ms } => {
                out.extend(ticks.to_le_bytes());
                out.extend(ms.to_le_bytes());
            }
            Self::ICur { digits } => out.extend(digits.to_le_bytes()),
        }
    }

    fn read(kind: MotionKind, b: &[u8]) -> Option<Self> {
        if b.len() != kind.args_len() {
            return None;
        }
        let f = || f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        let i = || i32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        let ms = || u16::from_le_bytes([b[4], b[5]]);
        Some(match kind {
            MotionKind::FRamp => Self::FRamp { pos: f() },
            MotionKind::FStep => Self::FStep { pos: f(), ms: ms() },
            MotionKind::FVel => Self::FVel { vel: f() },
            MotionKind::FCur => Self::FCur { amps: f() },
            MotionKind::IRamp => Self::IRamp { ticks: i() },
            MotionKind::IStep => Self::IStep {
                ticks: i(),
                ms: ms(),
            },
            MotionKind::IVel => Self::IVel { ticks: i() },
            MotionKind::ICur => Self::ICur {
                digits: i16::from_le_bytes([b[0], b[1]]),
            },
        })
    }
}

/// A command to one module.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Clear error and halt.
    Reset,
    /// Start homing.
    Home,
    /// Emergency stop.
    Halt,
    /// Recalculate the PID parameters.
    RecalcPid,
    /// Save the parameters (libm5api only).
    SaveParams,
    /// Write a parameter.
    Set(ParamValue),
    /// Read a parameter (sent on the GET id).
    Get(Param),
    /// Move; `ack` selects the …_ACK mode (extended acknowledge with the state).
    Move {
        /// The motion.
        motion: Motion,
        /// Extended acknowledge.
        ack: bool,
    },
}

/// A broadcast to every module (never answered).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Broadcast {
    /// Reset all.
    ResetAll,
    /// Home all.
    HomeAll,
    /// Halt all.
    HaltAll,
    /// Refresh the watchdog.
    WatchdogRefresh,
    /// Change the bitrate.
    SetBaud(Baud),
    /// Save positions.
    SavePos,
    /// Start the synchronised motion.
    StartMotion,
}

/// A module's reply on `0x0A0 + id`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reply {
    /// Reset done.
    Reset,
    /// Homing started.
    Home,
    /// Halted.
    Halt,
    /// PID recalculated.
    RecalcPid,
    /// Parameters saved.
    SaveParams,
    /// A parameter was written.
    SetAck(Param),
    /// A parameter's value.
    Value(ParamValue),
    /// A simple motion acknowledge.
    MotionAck(MotionKind),
    /// An extended motion acknowledge: the position and state when the command
    /// arrived.
    MotionState {
        /// The motion kind acknowledged.
        kind: MotionKind,
        /// Actual position, rad.
        pos: f32,
        /// Short state.
        state: ShortState,
        /// Digital I/O.
        dio: Dio,
    },
}

/// One PowerCube frame, typed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// PC → module.
    Command(ModuleId, Command),
    /// PC → all.
    Broadcast(Broadcast),
    /// Module → PC.
    Reply(ModuleId, Reply),
    /// Module → PC on `0x060 + id` (meaning unclear; kept raw).
    State(ModuleId, [u8; 8], u8),
}

/// Why a frame is not a PowerCube message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Extended ids and remote frames are not used.
    #[error("{0}: not a PowerCube frame (extended id or remote request)")]
    NotStandard(String),
    /// An id outside the protocol's ranges.
    #[error("{0}: identifier not used by the PowerCube protocol")]
    UnknownId(String),
    /// No data.
    #[error("{0}: empty frame")]
    Empty(String),
    /// Byte 0 is no command the frame's id allows.
    #[error("{frame}: unknown command 0x{code:02X}")]
    UnknownCommand {
        /// The frame.
        frame: String,
        /// Byte 0.
        code: u8,
    },
    /// Byte 1 is no known parameter.
    #[error("{frame}: unknown parameter 0x{par:02X}")]
    UnknownParam {
        /// The frame.
        frame: String,
        /// Byte 1.
        par: u8,
    },
    /// Byte 1 is no known motion mode.
    #[error("{frame}: unknown motion mode 0x{mode:02X}")]
    UnknownMode {
        /// The frame.
        frame: String,
        /// Byte 1.
        mode: u8,
    },
    /// The length does not fit the command.
    #[error("{frame}: {len} bytes, expected {expected}")]
    WrongLength {
        /// The frame.
        frame: String,
        /// Its length.
        len: usize,
        /// What was expected, e.g. `6` or `at least 2`.
        expected: String,
    },
    /// A reply from a module that was never addressed.
    #[error("{frame}: reply from module {module}, which was never addressed")]
    Unaddressed {
        /// The frame.
        frame: String,
        /// The module.
        module: u8,
    },
}

/// The frame of a message.
pub fn encode(m: &Message) -> CanFrame {
    let mut d = Vec::with_capacity(8);
    let id = match *m {
        Message::Command(id, c) => {
            let base = match c {
                Command::Get(_) => wire::BASE_GET,
                _ => wire::BASE_PUT,
            };
            match c {
                Command::Reset => d.push(wire::cmd::RESET),
                Command::Home => d.push(wire::cmd::HOME),
                Command::Halt => d.push(wire::cmd::HALT),
                Command::RecalcPid => d.push(wire::cmd::RECALC_PID),
                Command::SaveParams => d.push(wire::cmd::SAVE_PARAMS),
                Command::Set(pv) => {
                    d.extend([wire::cmd::SET_EXTENDED, pv.param.id()]);
                    pv.value.write(&mut d);
                }
                Command::Get(p) => d.extend([wire::cmd::GET_EXTENDED, p.id()]),
                Command::Move { motion, ack } => {
                    d.extend([wire::cmd::SET_MOTION, motion.kind().mode(ack)]);
                    motion.write(&mut d);
                }
            }
            base + u16::from(id.0)
        }
        Message::Broadcast(b) => {
            match b {
                Broadcast::ResetAll => d.push(wire::bcast::RESET_ALL),
                Broadcast::HomeAll => d.push(wire::bcast::HOME_ALL),
                Broadcast::HaltAll => d.push(wire::bcast::HALT_ALL),
                Broadcast::WatchdogRefresh => d.push(wire::bcast::WATCHDOG),
                Broadcast::SetBaud(baud) => d.extend([wire::bcast::SET_BAUD, baud.id()]),
                Broadcast::SavePos => d.push(wire::bcast::SAVE_POS),
                Broadcast::StartMotion => d.push(wire::bcast::START_MOTION),
            }
            wire::ID_BROADCAST
        }
        Message::Reply(id, r) => {
            match r {
                Reply::Reset => d.push(wire::cmd::RESET),
                Reply::Home => d.push(wire::cmd::HOME),
                Reply::Halt => d.push(wire::cmd::HALT),
                Reply::RecalcPid => d.push(wire::cmd::RECALC_PID),
                Reply::SaveParams => d.push(wire::cmd::SAVE_PARAMS),
                Reply::SetAck(p) => d.extend([wire::cmd::SET_EXTENDED, p.id()]),
                Reply::Value(pv) => {
                    d.extend([wire::cmd::GET_EXTENDED, pv.param.id()]);
                    pv.value.write(&mut d);
                }
                Reply::MotionAck(k) => {
                    d.extend([wire::cmd::SET_MOTION, k.mode(false), wire::SIMPLE_ACK_MARK]);
                }
                Reply::MotionState {
                    kind,
                    pos,
                    state,
                    dio,
                } => {
                    d.extend([wire::cmd::SET_MOTION, kind.mode(true)]);
                    d.extend(pos.to_le_bytes());
                    d.extend([state.0, dio.0]);
                }
            }
            wire::BASE_ACK + u16::from(id.0)
        }
        Message::State(id, data, len) => {
            d.extend_from_slice(&data[..usize::from(len.min(8))]);
            wire::BASE_STATE + u16::from(id.0)
        }
    };
    // Ids (at most 0x0FF) and lengths (at most 8) are in range by construction.
    CanFrame::standard_lossy(id, &d)
}

enum Dir {
    Put,
    Get,
    Ack,
    State,
}

/// The message in a frame, or why there is none. Never panics.
pub fn decode(f: &CanFrame) -> Result<Message, DecodeError> {
    let show = || f.to_string();
    if f.is_extended_id() || f.is_remote() {
        return Err(DecodeError::NotStandard(show()));
    }
    let raw = f.raw_id();
    let b = f.bytes();
    if raw == u32::from(wire::ID_BROADCAST) {
        let code = *b.first().ok_or_else(|| DecodeError::Empty(show()))?;
        let bc = match code {
            wire::bcast::RESET_ALL => Broadcast::ResetAll,
            wire::bcast::HOME_ALL => Broadcast::HomeAll,
            wire::bcast::HALT_ALL => Broadcast::HaltAll,
            wire::bcast::WATCHDOG => Broadcast::WatchdogRefresh,
            wire::bcast::SAVE_POS => Broadcast::SavePos,
            wire::bcast::START_MOTION => Broadcast::StartMotion,
            wire::bcast::SET_BAUD => {
                expect_len(f, 2, "2")?;
                return Baud::from_id(b[1])
                    .map(|x| Message::Broadcast(Broadcast::SetBaud(x)))
                    .ok_or(DecodeError::UnknownParam {
                        frame: show(),
                        par: b[1],
                    });
            }
            code => {
                return Err(DecodeError::UnknownCommand {
                    frame: show(),
                    code,
                });
            }
        };
        expect_len(f, 1, "1")?;
        return Ok(Message::Broadcast(bc));
    }
    let (dir, base) = match raw {
        0x0E0..=0x0FF => (Dir::Put, wire::BASE_PUT),
        0x0C0..=0x0DF => (Dir::Get, wire::BASE_GET),
        0x0A0..=0x0BF => (Dir::Ack, wire::BASE_ACK),
        0x060..=0x07F => (Dir::State, wire::BASE_STATE),
        _ => return Err(DecodeError::UnknownId(show())),
    };
    let Some(module) = ModuleId::new((raw - u32::from(base)) as u8) else {
        return Err(DecodeError::UnknownId(show()));
    };
    if let Dir::State = dir {
        let mut d = [0; 8];
        d[..b.len()].copy_from_slice(b);
        return Ok(Message::State(module, d, b.len() as u8));
    }
    let code = *b.first().ok_or_else(|| DecodeError::Empty(show()))?;
    let param = |i: usize| -> Result<Param, DecodeError> {
        let par = *b.get(i).ok_or_else(|| DecodeError::WrongLength {
            frame: show(),
            len: b.len(),
            expected: format!("at least {}", i + 1),
        })?;
        Param::from_id(par).ok_or(DecodeError::UnknownParam { frame: show(), par })
    };
    let value = |p: Param| -> Result<ParamValue, DecodeError> {
        let v = Value::read(p.kind(), &b[2..]).ok_or_else(|| DecodeError::WrongLength {
            frame: show(),
            len: b.len(),
            expected: (2 + p.kind().size()).to_string(),
        })?;
        Ok(ParamValue { param: p, value: v })
    };
    let mode = || -> Result<(MotionKind, bool), DecodeError> {
        let m = *b.get(1).ok_or_else(|| DecodeError::WrongLength {
            frame: show(),
            len: b.len(),
            expected: "at least 2".into(),
        })?;
        MotionKind::from_mode(m).ok_or(DecodeError::UnknownMode {
            frame: show(),
            mode: m,
        })
    };
    let unknown = || DecodeError::UnknownCommand {
        frame: show(),
        code,
    };
    match dir {
        Dir::Get => {
            if code != wire::cmd::GET_EXTENDED {
                return Err(unknown());
            }
            expect_len(f, 2, "2")?;
            Ok(Message::Command(module, Command::Get(param(1)?)))
        }
        Dir::Put => {
            let c = match code {
                wire::cmd::RESET => Command::Reset,
                wire::cmd::HOME => Command::Home,
                wire::cmd::HALT => Command::Halt,
                wire::cmd::RECALC_PID => Command::RecalcPid,
                wire::cmd::SAVE_PARAMS => Command::SaveParams,
                wire::cmd::SET_EXTENDED => {
                    let p = param(1)?;
                    return Ok(Message::Command(module, Command::Set(value(p)?)));
                }
                wire::cmd::SET_MOTION => {
                    let (kind, ack) = mode()?;
                    let motion =
                        Motion::read(kind, &b[2..]).ok_or_else(|| DecodeError::WrongLength {
                            frame: show(),
                            len: b.len(),
                            expected: (2 + kind.args_len()).to_string(),
                        })?;
                    return Ok(Message::Command(module, Command::Move { motion, ack }));
                }
                _ => return Err(unknown()),
            };
            expect_len(f, 1, "1")?;
            Ok(Message::Command(module, c))
        }
        Dir::Ack => {
            let r = match code {
                wire::cmd::RESET => Reply::Reset,
                wire::cmd::HOME => Reply::Home,
                wire::cmd::HALT => Reply::Halt,
                wire::cmd::RECALC_PID => Reply::RecalcPid,
                wire::cmd::SAVE_PARAMS => Reply::SaveParams,
                wire::cmd::SET_EXTENDED => Reply::SetAck(param(1)?),
                wire::cmd::GET_EXTENDED => Reply::Value(value(param(1)?)?),
                wire::cmd::SET_MOTION => {
                    let (kind, ack) = mode()?;
                    if ack {
                        expect_len(f, 8, "8")?;
                        Reply::MotionState {
                            kind,
                            pos: f32::from_le_bytes([b[2], b[3], b[4], b[5]]),
                            state: ShortState(b[6]),
                            dio: Dio(b[7]),
                        }
                    } else {
                        Reply::MotionAck(kind)
                    }
                }
                _ => return Err(unknown()),
            };
            Ok(Message::Reply(module, r))
        }
        Dir::State => unreachable!("handled above"),
    }
}

fn expect_len(f: &CanFrame, n: usize, what: &str) -> Result<(), DecodeError> {
    if f.len() == n {
        Ok(())
    } else {
        Err(DecodeError::WrongLength {
            frame: f.to_string(),
            len: f.len(),
            expected: what.into(),
        })
    }
}

/// The master's side of a conversation: decodes frames and refuses replies from
/// modules it never sent a command to.
#[derive(Debug, Clone, Default)]
pub struct Session {
    addressed: u32,
}

impl Session {
    /// Note a message about to be sent (commands mark their module as addressed).
    pub fn sent(&mut self, m: &Message) {
        if let Message::Command(id, _) = m {
            self.addressed |= 1 << id.0;
        }
    }

    /// Whether a command has been sent to `id`.
    pub fn addressed(&self, id: ModuleId) -> bool {
        self.addressed & (1 << id.0) != 0
    }

    /// Decode a received frame; a reply or state frame from a module never
    /// addressed is an error.
    pub fn decode(&self, f: &CanFrame) -> Result<Message, DecodeError> {
        let m = decode(f)?;
        match m {
            Message::Reply(id, _) | Message::State(id, ..) if !self.addressed(id) => {
                Err(DecodeError::Unaddressed {
                    frame: f.to_string(),
                    module: id.0,
                })
            }
            m => Ok(m),
        }
    }
}

#[cfg(test)]
mod tests;
