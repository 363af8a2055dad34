//! The instruction sets a lockstep kernel can run on: detected at start,
//! and one may be chosen for the process ([`Isa::activate`]; the
//! application does it from `IMSIM_ISA`). Every one gives the same bits.

use std::cell::Cell;
use std::sync::OnceLock;

/// The instruction set of this process, once chosen or first used.
static ACTIVE: OnceLock<Isa> = OnceLock::new();

thread_local! {
    /// An instruction set forced for this thread by [`Isa::with`].
    static FORCED: Cell<Option<Isa>> = const { Cell::new(None) };
}

/// An instruction set for the 8-lane operations. Every one gives the same
/// bits; they differ in speed only.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// x86-64 AVX-512F: one 512-bit register per 8 lanes.
    Avx512,
    /// x86-64 AVX2: two 256-bit registers per 8 lanes.
    Avx2,
    /// x86-64 SSE2 (the baseline): four 128-bit registers per 8 lanes.
    Sse2,
    /// Plain scalar code over arrays of 8, for targets without a
    /// hand-written lane type (aarch64: the compiler vectorises it for NEON
    /// without changing a bit). Not built on x86-64, where SSE2 is the
    /// baseline: one copy of every kernel fewer to compile.
    Portable,
}

impl Isa {
    /// Every instruction set, fastest first.
    pub const ALL: [Isa; 4] = [Isa::Avx512, Isa::Avx2, Isa::Sse2, Isa::Portable];

    /// The instruction set's name (`avx512`, `avx2`, `sse2`, `portable`).
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Sse2 => "sse2",
            Isa::Portable => "portable",
        }
    }

    /// Whether this CPU can run it.
    pub fn available(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Portable => false,
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Portable => true,
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The fastest instruction set this CPU has.
    pub fn best() -> Isa {
        Isa::ALL.into_iter().find(|i| i.available()).unwrap_or(Isa::BASELINE)
    }

    /// The instruction set every CPU of this target has: SSE2 on x86-64,
    /// the portable form elsewhere.
    pub const BASELINE: Isa = if cfg!(target_arch = "x86_64") { Isa::Sse2 } else { Isa::Portable };

    /// `self` if the CPU has it, else the fastest one it has.
    #[inline]
    pub fn usable(self) -> Isa {
        if self.available() { self } else { Isa::best() }
    }

    /// Makes `self` the instruction set of this process, before any
    /// lockstep work: an error if the CPU lacks it, or if the process already
    /// uses another one.
    pub fn activate(self) -> Result<(), String> {
        if !self.available() {
            let has: Vec<&str> = Isa::ALL.into_iter().filter(|i| i.available()).map(Isa::name).collect();
            return Err(format!("this CPU lacks {self} (it has {})", has.join(", ")));
        }
        let active = *ACTIVE.get_or_init(|| self);
        if active == self { Ok(()) } else { Err(format!("the process already runs on {active}")) }
    }

    /// The instruction set of this process: the one [`Isa::activate`] chose,
    /// else (and from then on) [`Isa::best`].
    pub fn active() -> Isa {
        *ACTIVE.get_or_init(Isa::best)
    }
}

impl Isa {
    /// The instruction set lockstep work started on this thread uses: the
    /// one [`Isa::with`] forces, else [`Isa::active`].
    pub fn current() -> Isa {
        FORCED.with(Cell::get).map_or_else(Isa::active, Isa::usable)
    }

    /// Runs `f` with [`Isa::current`] forced to `self` on this thread (for
    /// tests and benches that compare instruction sets in one process).
    pub fn with<R>(self, f: impl FnOnce() -> R) -> R {
        let before = FORCED.with(|c| c.replace(Some(self)));
        let r = f();
        FORCED.with(|c| c.set(before));
        r
    }
}

impl std::fmt::Display for Isa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Isa {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Isa::ALL.into_iter().find(|i| i.name() == s).ok_or_else(|| {
            format!("{s:?} is not an instruction set (expected avx512, avx2, sse2 or portable)")
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_the_baseline_is_always_there() {
        for isa in Isa::ALL {
            assert_eq!(isa.name().parse::<Isa>().unwrap(), isa);
        }
        assert!("avx".parse::<Isa>().unwrap_err().contains("\"avx\" is not an instruction set"));
        assert!(Isa::BASELINE.available());
        assert!(Isa::best().available());
        assert_eq!(Isa::BASELINE.usable(), Isa::BASELINE);
        // Exactly one of SSE2 and the portable form is built for a target.
        assert_ne!(Isa::Sse2.available(), Isa::Portable.available());
    }
}
