//! SocketCAN, the Linux CAN stack (crate `socketcan`): the transport for the lab's
//! bus (`--can socketcan:can0`).
//!
//! The interface's bitrate is the kernel's business (`ip link set can0 type can
//! bitrate 1000000`), not the socket's. Reads wait with `poll` up to the timeout;
//! error frames from the controller (bus-off, error passive…) become
//! [`TransportError::Adapter`]. On a kernel without CAN support, opening fails with
//! the operating system's error (EAFNOSUPPORT), which the message passes on.

use std::io::ErrorKind;
use std::time::Duration;

use socketcan::{CanSocket, Socket};

use super::{CanFrame, Transport, TransportError};

/// An open SocketCAN raw socket.
pub struct SocketCan {
    sock: CanSocket,
    name: String,
}

impl SocketCan {
    /// Open interface `iface` (e.g. `can0`).
    pub fn open(iface: &str) -> Result<Self, TransportError> {
        let name = format!("socketcan:{iface}");
        let sock = CanSocket::open(iface).map_err(|e| TransportError::Io {
            transport: name.clone(),
            message: format!(
                "cannot open CAN interface {iface}: {e} (is the interface up: `ip link set {iface} up type can bitrate 1000000`?)"
            ),
        })?;
        Ok(Self { sock, name })
    }
}

/// The socketcan frame of a frame.
pub(crate) fn to_socketcan(f: &CanFrame) -> Option<socketcan::CanFrame> {
    f.to_frame()
}

/// A frame from socketcan's, `Err` with a description for error frames.
pub(crate) fn from_socketcan(f: &socketcan::CanFrame) -> Result<CanFrame, String> {
    match f {
        socketcan::CanFrame::Error(e) => Err(format!("bus error: {}", e.into_error())),
        other => CanFrame::from_frame(other).ok_or_else(|| "unreadable frame".to_string()),
    }
}

impl Transport for SocketCan {
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        let f = to_socketcan(frame).ok_or_else(|| TransportError::Io {
            transport: self.name.clone(),
            message: format!("{frame}: not a classic CAN frame"),
        })?;
        self.sock.write_frame(&f).map_err(|e| TransportError::Io {
            transport: self.name.clone(),
            message: format!("write {frame}: {e}"),
        })
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<CanFrame>, TransportError> {
        match self.sock.read_frame_timeout(timeout) {
            Ok(f) => from_socketcan(&f)
                .map(Some)
                .map_err(|m| TransportError::Adapter {
                    transport: self.name.clone(),
                    message: m,
                }),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => Ok(None),
            Err(e) => Err(TransportError::Io {
                transport: self.name.clone(),
                message: format!("read: {e}"),
            }),
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_convert_both_ways() {
        for f in [
            CanFrame::standard(0x0E3, &[0x0B, 0x06, 0, 0, 0, 0x3F, 0x64, 0]).unwrap(),
            CanFrame::standard(0x100, &[0x02]).unwrap(),
            CanFrame::extended(0x1ABC_DEF0, &[]).unwrap(),
            CanFrame::remote(0x0C3, false, 2).unwrap(),
        ] {
            let s = to_socketcan(&f).expect("convert");
            assert_eq!(from_socketcan(&s), Ok(f));
            assert_eq!(socketcan::EmbeddedFrame::data(&s), f.bytes());
        }
    }

    #[test]
    fn opening_without_kernel_support_is_an_error_not_a_panic() {
        // These machines have no CAN in the kernel; with it, no such interface.
        match SocketCan::open("dfc-no-such-can9") {
            Err(e) => assert!(e.to_string().contains("dfc-no-such-can9"), "{e}"),
            Ok(_) => panic!("opened a CAN interface that should not exist"),
        }
    }
}
