//! Typed indices into the plan's per-kind tables (as naga's `Handle`): a
//! [`NodeId`] can only index nodes, so a coupling cannot mix up its ends.

macro_rules! ids {
    ($($(#[$doc:meta])* $name:ident => $what:literal;)*) => {$(
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(transparent)]
        pub struct $name(u32);

        impl $name {
            /// The id of entry `i` of its table.
            ///
            /// Tables are bounded far below `u32::MAX` entries (an architecture
            /// file is at most a few MB), so the index always fits.
            #[inline]
            pub const fn new(i: usize) -> Self {
                debug_assert!(i <= u32::MAX as usize);
                Self(i as u32)
            }

            /// Position in its table.
            #[inline]
            pub const fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl std::fmt::Debug for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, concat!($what, " {}"), self.0)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, concat!($what, " {}"), self.0)
            }
        }
    )*};
}

ids! {
    /// A dynamical node of [`Plan::nodes`](super::Plan::nodes).
    NodeId => "node";
    /// A dynamic neural field of [`Plan::fields`](super::Plan::fields).
    FieldId => "field";
    /// A peak readout of [`Plan::readouts`](super::Plan::readouts).
    ReadoutId => "readout";
    /// A timing system of [`Plan::timings`](super::Plan::timings).
    TimingId => "timing system";
    /// A select of [`Plan::selects`](super::Plan::selects), in evaluation order.
    SelectId => "select";
    /// A sensor port of [`Plan::sensors`](super::Plan::sensors).
    SensorId => "sensor";
    /// A motor port of [`Plan::motors`](super::Plan::motors).
    MotorId => "motor";
    /// An array sensor port of [`Plan::arrays`](super::Plan::arrays).
    ArrayId => "array sensor";
}
