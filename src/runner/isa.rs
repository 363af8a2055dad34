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
    let isa: Isa = name.parse().map_err(bad)?;
    isa.activate().map_err(bad)?;
    Ok(isa)
}
