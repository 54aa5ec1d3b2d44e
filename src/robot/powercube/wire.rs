//! Every number of the Amtec PowerCube (M5) protocol, in one place.
//!
//! From `reference/powercube-can.md` (collected from libm5api, RobWork and KTH driver
//! code); the sections cited are that file's. Nothing else in dfc writes a protocol
//! number: the codec maps these to typed values.

/// PC → module commands, set-parameter and motion ("PUT"), plus the module id (§1).
pub const BASE_PUT: u16 = 0x0E0;
/// PC → module get-parameter requests ("GET"), plus the module id (§1).
pub const BASE_GET: u16 = 0x0C0;
/// Module → PC replies and acknowledges ("ACK"), plus the module id (§1).
pub const BASE_ACK: u16 = 0x0A0;
/// Module → PC `MSGID_STATE`, plus the module id; meaning unclear (§1, §9).
pub const BASE_STATE: u16 = 0x060;
/// PC → all modules, no reply (§1).
pub const ID_BROADCAST: u16 = 0x100;
/// Lowest module address (§1).
pub const MIN_MODULE: u8 = 1;
/// Highest module address (`MAX_MODULES 31`, §1).
pub const MAX_MODULE: u8 = 31;

/// Command codes, byte 0 of a PUT/GET frame and of its reply (§2).
pub mod cmd {
    /// Reset: clear error and halt.
    pub const RESET: u8 = 0x00;
    /// Home: start homing.
    pub const HOME: u8 = 0x01;
    /// Halt: emergency stop.
    pub const HALT: u8 = 0x02;
    /// SetExtended: write a parameter.
    pub const SET_EXTENDED: u8 = 0x08;
    /// RecalcPID.
    pub const RECALC_PID: u8 = 0x09;
    /// GetExtended: read a parameter (on the GET id).
    pub const GET_EXTENDED: u8 = 0x0A;
    /// SetMotion: a motion command, mode in byte 1.
    pub const SET_MOTION: u8 = 0x0B;
    /// SaveParams (libm5api only).
    pub const SAVE_PARAMS: u8 = 0x10;
}

/// Broadcast codes on [`ID_BROADCAST`], byte 0 (§2).
pub mod bcast {
    /// ResetAll.
    pub const RESET_ALL: u8 = 0x00;
    /// HomeAll.
    pub const HOME_ALL: u8 = 0x01;
    /// HaltAll.
    pub const HALT_ALL: u8 = 0x02;
    /// WatchdogRefresh.
    pub const WATCHDOG: u8 = 0x07;
    /// SetBaud, baud id in byte 1.
    pub const SET_BAUD: u8 = 0x09;
    /// SavePos.
    pub const SAVE_POS: u8 = 0x0E;
    /// StartMotion / SyncMotion.
    pub const START_MOTION: u8 = 0x0F;
}

/// Baud ids of the SetBaud broadcast (§2, `BAUDRATEID_MOD_CAN_*`).
pub mod baud {
    /// 125 kbit/s.
    pub const B125K: u8 = 0;
    /// 250 kbit/s.
    pub const B250K: u8 = 1;
    /// 500 kbit/s.
    pub const B500K: u8 = 2;
    /// 1000 kbit/s.
    pub const B1M: u8 = 3;
}

/// Motion modes, byte 1 of SetMotion (§3).
pub mod mode {
    /// Ramp to a position (f32).
    pub const FRAMP: u8 = 0x04;
    /// Step to a position (f32) in a time (u16 ms).
    pub const FSTEP: u8 = 0x06;
    /// Velocity (f32).
    pub const FVEL: u8 = 0x07;
    /// Current (f32, A).
    pub const FCUR: u8 = 0x08;
    /// Ramp in encoder ticks (i32).
    pub const IRAMP: u8 = 0x09;
    /// Step in ticks (i32) and time (u16 ms).
    pub const ISTEP: u8 = 0x0B;
    /// Velocity in ticks/s (i32).
    pub const IVEL: u8 = 0x0C;
    /// Current in digits (i16).
    pub const ICUR: u8 = 0x0D;
    /// FRAMP with the extended acknowledge.
    pub const FRAMP_ACK: u8 = 0x0E;
    /// FSTEP with the extended acknowledge.
    pub const FSTEP_ACK: u8 = 0x10;
    /// FVEL with the extended acknowledge.
    pub const FVEL_ACK: u8 = 0x11;
    /// FCUR with the extended acknowledge.
    pub const FCUR_ACK: u8 = 0x12;
    /// IRAMP with the extended acknowledge.
    pub const IRAMP_ACK: u8 = 0x13;
    /// ISTEP with the extended acknowledge.
    pub const ISTEP_ACK: u8 = 0x15;
    /// IVEL with the extended acknowledge.
    pub const IVEL_ACK: u8 = 0x16;
    /// ICUR with the extended acknowledge.
    pub const ICUR_ACK: u8 = 0x17;
}

/// Third byte of a simple motion acknowledge as RobWork reads it (§2; not
/// confirmed, so the decoder does not require it).
pub const SIMPLE_ACK_MARK: u8 = 0x64;

/// Parameter ids, byte 1 of SetExtended/GetExtended (§4).
pub mod par {
    /// DefCubeSerial, u32.
    pub const DEF_CUBE_SERIAL: u8 = 0x1A;
    /// DefConfig, u32.
    pub const DEF_CONFIG: u8 = 0x1B;
    /// DefVersion, u16.
    pub const DEF_VERSION: u8 = 0x1D;
    /// DefAddress, u8.
    pub const DEF_ADDRESS: u8 = 0x20;
    /// DefCanBaud, u8.
    pub const DEF_CAN_BAUD: u8 = 0x22;
    /// PosCount, i32 ticks.
    pub const POS_COUNT: u8 = 0x24;
    /// DIO, u32.
    pub const DIO: u8 = 0x26;
    /// CubeState, u32.
    pub const CUBE_STATE: u8 = 0x27;
    /// Config, u32.
    pub const CONFIG: u8 = 0x39;
    /// IncRatio, f32.
    pub const INC_RATIO: u8 = 0x3B;
    /// ActPos, f32 rad.
    pub const ACT_POS: u8 = 0x3C;
    /// DeltaPos (following error), f32 rad.
    pub const DELTA_POS: u8 = 0x3F;
    /// MaxDeltaPos, f32 rad.
    pub const MAX_DELTA_POS: u8 = 0x40;
    /// ActVel, f32 rad/s.
    pub const ACT_VEL: u8 = 0x41;
    /// IPolVel, f32 rad/s.
    pub const IPOL_VEL: u8 = 0x42;
    /// MinPos, f32 rad.
    pub const MIN_POS: u8 = 0x45;
    /// MaxPos, f32 rad.
    pub const MAX_POS: u8 = 0x46;
    /// MaxVel, f32 rad/s.
    pub const MAX_VEL: u8 = 0x48;
    /// MaxAcc, f32 rad/s².
    pub const MAX_ACC: u8 = 0x4A;
    /// MaxCur, f32 A.
    pub const MAX_CUR: u8 = 0x4C;
    /// Cur, f32 A.
    pub const CUR: u8 = 0x4D;
    /// TargetVel (ramp velocity), f32 rad/s.
    pub const TARGET_VEL: u8 = 0x4F;
    /// TargetAcc (ramp acceleration), f32 rad/s².
    pub const TARGET_ACC: u8 = 0x50;
    /// Setup, u32.
    pub const SETUP: u8 = 0x58;
    /// HomeOffset, f32 rad.
    pub const HOME_OFFSET: u8 = 0x59;
    /// PosStateDio: f32 + u8 + u8 (firmware ≥ 0x2518 / 0x3518).
    pub const POS_STATE_DIO: u8 = 0x62;
}

/// CubeState bits (parameter 0x27, u32; §4).
pub mod state {
    /// ERROR.
    pub const ERROR: u32 = 0x1;
    /// HOME_OK.
    pub const HOME_OK: u32 = 0x2;
    /// HALTED.
    pub const HALTED: u32 = 0x4;
    /// POWERFAULT.
    pub const POWERFAULT: u32 = 0x8;
    /// TOW_ERROR (following error too large).
    pub const TOW_ERROR: u32 = 0x10;
    /// COMM_ERROR.
    pub const COMM_ERROR: u32 = 0x20;
    /// SWR (reference switch).
    pub const SWR: u32 = 0x40;
    /// SW1 (limit switch 1).
    pub const SW1: u32 = 0x80;
    /// SW2 (limit switch 2).
    pub const SW2: u32 = 0x100;
    /// BRAKEACTIVE.
    pub const BRAKEACTIVE: u32 = 0x200;
    /// CURLIMIT.
    pub const CURLIMIT: u32 = 0x400;
    /// MOTION.
    pub const MOTION: u32 = 0x800;
    /// RAMP_ACC.
    pub const RAMP_ACC: u32 = 0x1000;
    /// RAMP_STEADY.
    pub const RAMP_STEADY: u32 = 0x2000;
    /// RAMP_DEC.
    pub const RAMP_DEC: u32 = 0x4000;
    /// RAMP_END.
    pub const RAMP_END: u32 = 0x8000;
    /// INPROGRESS (a step is executing).
    pub const INPROGRESS: u32 = 0x10000;
    /// FULLBUFFER (one step queued).
    pub const FULLBUFFER: u32 = 0x20000;
    /// POW_VOLT_ERR.
    pub const POW_VOLT_ERR: u32 = 0x40000;
    /// POW_FET_TEMP.
    pub const POW_FET_TEMP: u32 = 0x80000;
    /// POW_WDG_TEMP.
    pub const POW_WDG_TEMP: u32 = 0x100000;
    /// POW_SHORTCUR.
    pub const POW_SHORTCUR: u32 = 0x200000;
    /// POW_HALLERR.
    pub const POW_HALLERR: u32 = 0x400000;
    /// POW_INTEGRALERR.
    pub const POW_INTEGRALERR: u32 = 0x800000;
    /// CPU_OVERLOAD.
    pub const CPU_OVERLOAD: u32 = 0x1000000;
    /// BEYOND_HARD (hard limit passed).
    pub const BEYOND_HARD: u32 = 0x2000000;
    /// BEYOND_SOFT (soft limit passed).
    pub const BEYOND_SOFT: u32 = 0x4000000;
    /// POW_SETUP_ERR (libm5api: LOGIC_VOLT).
    pub const POW_SETUP_ERR: u32 = 0x8000000;
}

/// Short-state bits, byte 6 of an extended motion acknowledge (§3).
pub mod short {
    /// NOT_OK (= ERROR, or not HOME_OK, or HALTED).
    pub const NOT_OK: u8 = 0x01;
    /// SWR.
    pub const SWR: u8 = 0x02;
    /// SW1.
    pub const SW1: u8 = 0x04;
    /// SW2.
    pub const SW2: u8 = 0x08;
    /// MOTION.
    pub const MOTION: u8 = 0x10;
    /// RAMP_END.
    pub const RAMP_END: u8 = 0x20;
    /// INPROGRESS.
    pub const INPROGRESS: u8 = 0x40;
    /// FULLBUFFER.
    pub const FULLBUFFER: u8 = 0x80;
}

/// Config bits (parameter 0x39, u32; §4).
pub mod config {
    /// The broadcast watchdog refresh must be sent (KTH: every 40 ms).
    pub const WATCHDOG_ENABLE: u32 = 0x0100_0000;
    /// The module waits for the broadcast StartMotion before it moves.
    pub const SYNC_MOTION: u32 = 0x0800_0000;
    /// No acknowledges.
    pub const DISABLE_ACK: u32 = 0x0400_0000;
    /// Motor disabled on halt.
    pub const DISABLE_ON_HALT: u32 = 0x0080_0000;
}
