//! The instruction sets [`Simulation::step`] is compiled for, and the dispatch.

use std::sync::Arc;

use super::{Simulation, StepError};

/// Instruction sets [`Simulation::step`] is compiled for, narrowest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64; `mul_add` in software, slow).
    Baseline,
    /// AVX2 + FMA (256-bit vectors).
    Avx2,
    /// AVX-512F + FMA (512-bit vectors).
    Avx512,
}

impl Isa {
    /// The widest set this CPU supports.
    pub fn detect_cpu() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::arch::is_x86_feature_detected!("fma");
            let avx2 = fma && std::arch::is_x86_feature_detected!("avx2");
            if avx2 && std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if avx2 {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }

    /// [`Isa::detect_cpu`], narrowed by the `DFC_ISA` environment variable.
    pub fn detect() -> Isa {
        let cpu = Isa::detect_cpu();
        match std::env::var("DFC_ISA").as_deref() {
            Ok("baseline") => Isa::Baseline,
            Ok("avx2") => cpu.min(Isa::Avx2),
            _ => cpu,
        }
    }
}

impl Simulation {
    /// Advance the state by one step of `dt` (see the module doc for the order).
    ///
    /// The step is compiled three times — baseline x86-64, AVX2 and AVX-512 — and
    /// the widest one the CPU supports runs (detected once in [`Simulation::new`];
    /// `DFC_ISA=baseline|avx2|avx512` narrows it, for benchmarks). The arithmetic is
    /// the same in all three (no reassociation; fused multiply-adds only where the
    /// source says `mul_add`, which is correctly rounded in software too), so the
    /// results are bit-identical whichever runs (tested).
    pub fn step(&mut self) -> Result<(), StepError> {
        #[cfg(target_arch = "x86_64")]
        match self.st.isa {
            // SAFETY: `Isa::detect` selected these only if the CPU has the features.
            Isa::Avx512 => return unsafe { self.step_avx512() },
            Isa::Avx2 => return unsafe { self.step_avx2() },
            Isa::Baseline => {}
        }
        self.step_impl()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,avx512f")]
    unsafe fn step_avx512(&mut self) -> Result<(), StepError> {
        self.step_impl()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn step_avx2(&mut self) -> Result<(), StepError> {
        self.step_impl()
    }

    /// Select the instruction set for [`Simulation::step`] (see there); for tests and
    /// benchmarks. A set the CPU lacks falls back to the widest it has.
    pub fn set_isa(&mut self, isa: Isa) {
        let st = Arc::make_mut(&mut self.st);
        st.isa = isa.min(Isa::detect_cpu());
    }

    /// The instruction set in use.
    pub fn isa(&self) -> Isa {
        self.st.isa
    }
}
