//! Refusing up front what cannot fit the machine's memory: a run keeps
//! every replication's result until it writes them, and the state of the
//! groups under way. [`check`] compares an estimate with the machine's
//! memory (`MemTotal` of `/proc/meminfo`; no check where it cannot be read)
//! before anything runs, so that 4,294,967,295 replications are one line,
//! not an allocation failure hours later.

use crate::error::{Error, Result};

/// Bytes one replication's result takes until it is written: its outcome,
/// its row, and its share of `results.json` and `replications.csv`, which
/// are encoded whole before they are written. An estimate with a margin:
/// with 8 tasks a replication's line of `results.json` and row of
/// `replications.csv` hold about 1.6 KB of text together.
pub const RESULT_BYTES: u64 = 2_560;

/// Bytes of one replication's state while its group runs: ≈ 36 KB for
/// `sap-td`, the largest (docs/performance.md), with room for its bevy world.
pub const STATE_BYTES: u64 = 40 * 1024;

/// The estimated peak memory of a run of `replications` in groups of
/// `group_size` on `threads` threads (an experiment's evaluations are in
/// its logs, not in memory).
pub fn need(replications: u64, group_size: usize, threads: usize) -> u64 {
    let live = (group_size as u64).min(replications).saturating_mul(threads as u64);
    replications
        .saturating_mul(RESULT_BYTES)
        .saturating_add(live.min(replications).saturating_mul(STATE_BYTES))
}

/// Refuses (bad input, exit code 2) a run whose [`need`] exceeds the
/// machine's memory, with both figures and what to do.
pub fn check(replications: u64, group_size: usize, threads: usize) -> Result<()> {
    let need = need(replications, group_size, threads);
    match total() {
        Some(total) if need > total => Err(Error::Input(format!(
            "{replications} replications would need about {} of memory, this machine has {}: run fewer, or split them into parts with --shard K/N (imsim run)",
            gigabytes(need),
            gigabytes(total)
        ))),
        _ => Ok(()),
    }
}

/// `bytes` in GB, for messages.
fn gigabytes(bytes: u64) -> String {
    format!("{:.1} GB", bytes as f64 / 1e9)
}

/// The machine's memory in bytes, if the system says.
fn total() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_counts_results_and_live_groups() {
        assert_eq!(need(10, 64, 2), 10 * RESULT_BYTES + 10 * STATE_BYTES);
        assert_eq!(need(1000, 64, 2), 1000 * RESULT_BYTES + 128 * STATE_BYTES);
        assert_eq!(need(u64::MAX, usize::MAX, 2), u64::MAX, "saturates");
        let e = check(u64::from(u32::MAX), 64, 2);
        if total().is_some() {
            let e = e.unwrap_err();
            assert_eq!(e.exit_code(), 2);
            let e = e.to_string();
            assert!(e.starts_with("4294967295 replications would need about 10995.1 GB of memory"), "{e}");
        }
        assert!(check(20, 64, 2).is_ok());
    }
}
