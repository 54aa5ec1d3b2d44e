//! The real-robot side: the CoRA arm (thesis sec. 4.1.3) on its Amtec PowerCube CAN
//! bus.
//!
//! ```text
//! robots/cora.toml ─description─▶ Robot ─kinematics─▶ joint targets (IK) / racket pose (FK)
//!   link: start-up (scan, reset, home, limits) → FSTEP_ACK per joint + 0x100 [0F] per period
//!   powercube: typed messages ⇄ frames      can: Transport (SocketCAN, SLCAN, in-process)
//!   sim: simulated modules answering the frames real ones answer, with injectable faults
//!   world: RobotWorld — the plane world with its racket driven through all of the above
//! ```
//! See `docs/cora.md` for the wiring, the start-up sequence and the fault table.

pub mod can;
pub mod clock;
pub mod description;
pub(crate) mod diag;
pub mod kinematics;
pub mod link;
pub mod powercube;
pub mod sim;
pub mod world;
