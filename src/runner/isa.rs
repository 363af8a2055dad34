//! The instruction set the lane kernels of this process run on
//! (docs/model.md §7): `IMSIM_ISA` (`avx512`, `avx2`, `sse2`, `portable`)
//! if set, else the fastest the CPU has. Every one gives the same bits, so
//! the choice changes speed only; a name that is not an instruction set, or
//! one this CPU lacks, is refused rather than replaced (a benchmark would
//! carry the wrong label).

use crate::error::{Error, Result};
use imsim_systems::simd::Isa;

/// The environment variable that forces an instruction set.
pub const VAR: &str = "IMSIM_ISA";

/// Chooses the process's instruction set from `IMSIM_ISA` (unset: the
/// fastest); call once, before any run. Bad input names the variable.
pub fn choose_from_env() -> Result<Isa> {
    let Some(name) = std::env::var_os(VAR) else {
        return Ok(Isa::active());
    };
    let name = name.to_string_lossy();
    let bad = |why: String| {
        Error::Input(format!("{VAR}={name}: {why}; unset {VAR} to use the fastest the CPU has"))
    };
    let isa: Isa =
        name.parse().map_err(|e: String| bad(format!("{e}; this build accepts {}", accepted())))?;
    if !isa.available() {
        let has: Vec<&str> = Isa::ALL.into_iter().filter(|i| i.available()).map(Isa::name).collect();
        let why = if !built().contains(&isa) {
            format!(
                "`{isa}` is the form of other targets ({}); this build ({}) accepts {}",
                if cfg!(target_arch = "x86_64") { "aarch64 and the rest" } else { "x86-64" },
                std::env::consts::ARCH,
                accepted()
            )
        } else {
            format!("this CPU lacks {isa}")
        };
        return Err(bad(format!("{why}, and this CPU has {}", has.join(", "))));
    }
    isa.activate().map_err(bad)?;
    Ok(isa)
}

/// The instruction sets this build has kernels for (x86-64: `avx512`,
/// `avx2` and `sse2`; any other target: `portable`).
fn built() -> Vec<Isa> {
    Isa::ALL.into_iter().filter(|i| (*i == Isa::Portable) != cfg!(target_arch = "x86_64")).collect()
}

/// [`built`]'s names, as a list for a message.
fn accepted() -> String {
    let names: Vec<&str> = built().into_iter().map(Isa::name).collect();
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.join(""),
    }
}
