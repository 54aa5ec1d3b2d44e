//! One classic CAN 2.0 frame, the unit every transport moves.
//!
//! [`CanFrame`] implements [`embedded_can::Frame`], the seam between the PowerCube
//! protocol and the drivers: frames convert to and from any driver's own frame type
//! that implements the same trait (socketcan's `CanFrame` does) with
//! [`CanFrame::from_frame`] and [`CanFrame::to_frame`].

use std::fmt;

use embedded_can::{ExtendedId, Frame, Id, StandardId};

/// Largest standard (11-bit) identifier.
pub(super) const MAX_STANDARD_ID: u32 = 0x7FF;
/// Largest extended (29-bit) identifier.
pub(super) const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;

/// A classic CAN frame: an 11- or 29-bit identifier and up to 8 data bytes (or a
/// remote request with a length and no data).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    id: u32,
    extended: bool,
    remote: bool,
    len: u8,
    data: [u8; 8],
}

impl CanFrame {
    /// A standard-id data frame; `None` when `id > 0x7FF` or more than 8 bytes.
    pub fn standard(id: u16, data: &[u8]) -> Option<Self> {
        Self::build(u32::from(id), false, false, data.len(), data)
    }

    /// A standard-id data frame from parts known to be in range: the id is masked
    /// to 11 bits and the data cut to 8 bytes.
    pub(crate) fn standard_lossy(id: u16, data: &[u8]) -> Self {
        let n = data.len().min(8);
        let mut d = [0; 8];
        d[..n].copy_from_slice(&data[..n]);
        Self {
            id: u32::from(id) & MAX_STANDARD_ID,
            extended: false,
            remote: false,
            len: n as u8,
            data: d,
        }
    }

    /// An extended-id data frame; `None` when `id > 0x1FFFFFFF` or more than 8 bytes.
    pub fn extended(id: u32, data: &[u8]) -> Option<Self> {
        Self::build(id, true, false, data.len(), data)
    }

    /// A remote request; `None` when the id or `len > 8` is out of range.
    pub fn remote(id: u32, extended: bool, len: usize) -> Option<Self> {
        Self::build(id, extended, true, len, &[])
    }

    fn build(id: u32, extended: bool, remote: bool, len: usize, data: &[u8]) -> Option<Self> {
        let max = if extended {
            MAX_EXTENDED_ID
        } else {
            MAX_STANDARD_ID
        };
        if id > max || len > 8 || data.len() > 8 {
            return None;
        }
        let mut d = [0; 8];
        d[..data.len()].copy_from_slice(data);
        Some(Self {
            id,
            extended,
            remote,
            len: len as u8,
            data: d,
        })
    }

    /// The identifier as a number (11 or 29 bits).
    pub fn raw_id(&self) -> u32 {
        self.id
    }

    /// Whether the identifier is 29-bit.
    pub fn is_extended_id(&self) -> bool {
        self.extended
    }

    /// Whether this is a remote request.
    pub fn is_remote(&self) -> bool {
        self.remote
    }

    /// Data length code (number of data bytes, or the requested length of a remote
    /// frame).
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// Whether the frame carries no data bytes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The data bytes (empty for a remote frame).
    pub fn bytes(&self) -> &[u8] {
        if self.remote {
            &[]
        } else {
            &self.data[..usize::from(self.len)]
        }
    }

    /// Convert from any driver's frame.
    pub fn from_frame(f: &impl Frame) -> Option<Self> {
        let (id, ext) = match f.id() {
            Id::Standard(s) => (u32::from(s.as_raw()), false),
            Id::Extended(e) => (e.as_raw(), true),
        };
        if f.is_remote_frame() {
            Self::remote(id, ext, f.dlc())
        } else {
            Self::build(id, ext, false, f.data().len(), f.data())
        }
    }

    /// Convert into any driver's frame type.
    pub fn to_frame<F: Frame>(&self) -> Option<F> {
        let id = self.embedded_id()?;
        if self.remote {
            F::new_remote(id, self.len())
        } else {
            F::new(id, self.bytes())
        }
    }

    fn embedded_id(&self) -> Option<Id> {
        if self.extended {
            ExtendedId::new(self.id).map(Id::Extended)
        } else {
            StandardId::new(self.id as u16).map(Id::Standard)
        }
    }
}

impl Frame for CanFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        match id.into() {
            Id::Standard(s) => Self::standard(s.as_raw(), data),
            Id::Extended(e) => Self::extended(e.as_raw(), data),
        }
    }

    fn new_remote(id: impl Into<Id>, dlc: usize) -> Option<Self> {
        match id.into() {
            Id::Standard(s) => Self::remote(u32::from(s.as_raw()), false, dlc),
            Id::Extended(e) => Self::remote(e.as_raw(), true, dlc),
        }
    }

    fn is_extended(&self) -> bool {
        self.extended
    }

    fn is_remote_frame(&self) -> bool {
        self.remote
    }

    fn id(&self) -> Id {
        // Constructors keep the id in range, so both conversions succeed.
        self.embedded_id().unwrap_or(Id::Standard(StandardId::ZERO))
    }

    fn dlc(&self) -> usize {
        self.len()
    }

    fn data(&self) -> &[u8] {
        self.bytes()
    }
}

impl fmt::Debug for CanFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// `0x0E3 [0B 06 00 00 00 3F 64 00]`, the notation of the protocol notes.
impl fmt::Display for CanFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.extended {
            write!(f, "0x{:08X} ", self.id)?;
        } else {
            write!(f, "0x{:03X} ", self.id)?;
        }
        if self.remote {
            return write!(f, "remote({})", self.len);
        }
        f.write_str("[")?;
        for (i, b) in self.bytes().iter().enumerate() {
            if i > 0 {
                f.write_str(" ")?;
            }
            write!(f, "{b:02X}")?;
        }
        f.write_str("]")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_notation() {
        let f = CanFrame::standard(0x0E3, &[0x0B, 0x06, 0, 0, 0, 0x3F, 0x64, 0]).unwrap();
        assert_eq!(f.to_string(), "0x0E3 [0B 06 00 00 00 3F 64 00]");
        assert!(CanFrame::standard(0x800, &[]).is_none());
        assert!(CanFrame::standard(1, &[0; 9]).is_none());
        assert!(CanFrame::extended(0x2000_0000, &[]).is_none());
        let r = CanFrame::remote(0x123, false, 4).unwrap();
        assert!(r.bytes().is_empty() && r.len() == 4);
        let back: CanFrame = f.to_frame().unwrap();
        assert_eq!(back, f);
        assert_eq!(CanFrame::from_frame(&r), Some(r));
    }
}
