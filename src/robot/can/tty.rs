//! Serial devices and pseudo-terminals in raw mode, read with a timeout.

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::fd::{AsFd, OwnedFd};
use std::os::unix::fs::OpenOptionsExt;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
use nix::sys::termios::{self, BaudRate, SetArg};

/// An open serial device or pseudo-terminal side, raw, non-blocking.
pub(crate) struct Tty {
    file: File,
}

fn raw(fd: impl AsFd) -> io::Result<()> {
    let mut t = termios::tcgetattr(&fd).map_err(io::Error::from)?;
    termios::cfmakeraw(&mut t);
    // USB CDC adapters ignore the line speed; a pseudo-terminal accepts any.
    let _ = termios::cfsetspeed(&mut t, BaudRate::B115200);
    termios::tcsetattr(&fd, SetArg::TCSANOW, &t).map_err(io::Error::from)
}

fn millis_up(d: Duration) -> PollTimeout {
    let ms = d.as_nanos().div_ceil(1_000_000).min(i32::MAX as u128) as i32;
    PollTimeout::try_from(ms).unwrap_or(PollTimeout::MAX)
}

impl Tty {
    /// Open `path` read-write, not as the controlling terminal, in raw mode.
    pub(crate) fn open(path: &str) -> io::Result<Self> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc_flags())
            .open(path)?;
        raw(&file)?;
        Ok(Self { file })
    }

    /// Use an already open descriptor (set to raw mode and non-blocking).
    pub(crate) fn from_fd(fd: OwnedFd) -> io::Result<Self> {
        let file = File::from(fd);
        set_nonblocking(&file)?;
        Ok(Self { file })
    }

    /// Read what is there within `timeout`: `Ok(None)` on timeout, `Ok(Some(0))` at
    /// end of file.
    pub(crate) fn read_timeout(
        &mut self,
        buf: &mut [u8],
        timeout: Duration,
    ) -> io::Result<Option<usize>> {
        let deadline = Instant::now() + timeout;
        loop {
            match self.file.read(buf) {
                Ok(n) => return Ok(Some(n)),
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let mut fds = [PollFd::new(self.file.as_fd(), PollFlags::POLLIN)];
            match poll(&mut fds, millis_up(deadline - now)) {
                Ok(0) => return Ok(None),
                Ok(_) => {}
                Err(nix::errno::Errno::EINTR) => {}
                Err(e) => return Err(e.into()),
            }
        }
    }

    /// Write all of `bytes`, waiting at most `timeout` for room.
    pub(crate) fn write_all_timeout(
        &mut self,
        mut bytes: &[u8],
        timeout: Duration,
    ) -> io::Result<()> {
        let deadline = Instant::now() + timeout;
        while !bytes.is_empty() {
            match self.file.write(bytes) {
                Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
                Ok(n) => bytes = &bytes[n..],
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    let now = Instant::now();
                    if now >= deadline {
                        return Err(io::Error::new(
                            io::ErrorKind::TimedOut,
                            "the device took no more data",
                        ));
                    }
                    let mut fds = [PollFd::new(self.file.as_fd(), PollFlags::POLLOUT)];
                    let _ = poll(&mut fds, millis_up(deadline - now));
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

fn libc_flags() -> i32 {
    use nix::fcntl::OFlag;
    (OFlag::O_NOCTTY | OFlag::O_NONBLOCK).bits()
}

fn set_nonblocking(f: &File) -> io::Result<()> {
    use nix::fcntl::{FcntlArg, OFlag, fcntl};
    let flags = fcntl(f, FcntlArg::F_GETFL).map_err(io::Error::from)?;
    let flags = OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK;
    fcntl(f, FcntlArg::F_SETFL(flags)).map_err(io::Error::from)?;
    Ok(())
}

/// A pseudo-terminal pair: the master side to serve on, and the path of the slave
/// side that a client opens. The slave stays open here too, so the master keeps
/// working while no client is connected.
pub(crate) struct Pty {
    /// The master side.
    pub(crate) master: Tty,
    /// Path of the slave side, e.g. `/dev/pts/3`.
    pub(crate) path: PathBuf,
    pub(crate) slave: OwnedFd,
}

/// Open a pseudo-terminal pair with the slave in raw mode (no echo, no line
/// editing), so bytes pass through unchanged.
pub(crate) fn openpty() -> io::Result<Pty> {
    let p = nix::pty::openpty(None, None).map_err(io::Error::from)?;
    raw(&p.slave)?;
    let path = nix::unistd::ttyname(&p.slave).map_err(io::Error::from)?;
    Ok(Pty {
        master: Tty::from_fd(p.master)?,
        path,
        slave: p.slave,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pty_passes_bytes_both_ways_raw() {
        let mut pty = openpty().expect("openpty");
        let mut client = Tty::open(pty.path.to_str().unwrap()).expect("open slave");
        client
            .write_all_timeout(b"t0E31\x00\r", Duration::from_secs(1))
            .unwrap();
        let mut buf = [0u8; 64];
        let n = pty
            .master
            .read_timeout(&mut buf, Duration::from_secs(1))
            .unwrap()
            .unwrap();
        assert_eq!(&buf[..n], b"t0E31\x00\r");
        pty.master
            .write_all_timeout(b"z\r", Duration::from_secs(1))
            .unwrap();
        let n = client
            .read_timeout(&mut buf, Duration::from_secs(1))
            .unwrap()
            .unwrap();
        assert_eq!(&buf[..n], b"z\r", "raw mode: no echo, no CR translation");
        assert_eq!(
            pty.master
                .read_timeout(&mut buf, Duration::from_millis(20))
                .unwrap(),
            None
        );
    }
}
