//! The golden test: a fixed short run whose per-replication digests are
//! committed here. A change of any digest is a change of results: make it
//! only on purpose, say why in the commit, and regenerate the table with
//!     IMSIM_PRINT_GOLDEN=1 cargo test golden -- --nocapture

use crate::common::{mixed, params_every, run};
use imsim_systems::simd::Isa;

/// (condition, replication) → digest of the final state and evaluation record
/// after 3,000 trials, master seed 1, η_p = 0.05, evaluations every 500 trials.
const GOLDEN: [(&str, u32, u64); 14] = [
    ("sap", 0, 0x5d4075460dcf20c2),
    ("sap", 1, 0x8d01c3b95c004aa6),
    ("sp", 0, 0xa606471fd9b1e74b),
    ("sp", 1, 0xb4061a6b8f5645b9),
    ("sap-td", 0, 0x40bcd52dfbf27dc1),
    ("sap-td", 1, 0xd5d3f8171bbee94b),
    ("sp-td", 0, 0x0224e5d75b36553b),
    ("sp-td", 1, 0x7a7cd774186c0933),
    ("tp", 0, 0xe4d1d1a5d0bf3cf8),
    ("tp", 1, 0xa9152114a223ecc1),
    ("random", 0, 0x665d6a451a9a9324),
    ("random", 1, 0x17c0ec8fac27aaca),
    ("tp-pi", 0, 0x007f733d9ec89d61),
    ("tp-pi", 1, 0xfef1f8b0d098e7b3),
];

#[test]
fn golden_digests_are_unchanged() {
    let inits = mixed(2, 3000);
    let (outcomes, _, _) = run(&params_every(500), &inits, false);
    let got: Vec<(&str, u32, u64)> = inits
        .iter()
        .zip(&outcomes)
        .map(|(init, o)| {
            let imsim_systems::spawn::Role::Condition(c, _) = init.role else { unreachable!() };
            (c.name(), init.id % 2, o.digest)
        })
        .collect();
    if std::env::var_os("IMSIM_PRINT_GOLDEN").is_some() {
        for (c, k, d) in &got {
            println!("    (\"{c}\", {k}, 0x{d:016x}),");
        }
    }
    assert_eq!(got, GOLDEN, "results changed: see this file's header");
}

#[test]
fn golden_digests_are_the_same_on_every_instruction_set_of_this_cpu() {
    // One world of 14: the batch steps it on this thread, where `Isa::with` holds.
    let inits = mixed(2, 3000);
    let want: Vec<u64> = GOLDEN.iter().map(|g| g.2).collect();
    let isas: Vec<Isa> = Isa::ALL.into_iter().filter(|i| i.available()).collect();
    assert!(isas.contains(&Isa::Portable), "the portable form runs everywhere");
    for isa in isas {
        let (outcomes, _, _) = isa.with(|| run(&params_every(500), &inits, false));
        let got: Vec<u64> = outcomes.iter().map(|o| o.digest).collect();
        assert_eq!(got, want, "results on {isa} differ from the golden table");
    }
}
