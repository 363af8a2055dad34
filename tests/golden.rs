//! The golden test: a fixed short run whose per-replication digests are
//! committed here. A change of any digest is a change of results: make it
//! only on purpose, say why in the commit, and regenerate the table with
//!     IMSIM_PRINT_GOLDEN=1 cargo test golden -- --nocapture

use crate::common::{mixed, params_every, run};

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

/// A replication made to fault on purpose (a learning rate so large that a
/// critic weight overflows, then `inf - inf` makes a NaN): its digest is
/// pinned, so it must be the same on every instruction set, although x86
/// and aarch64 give that NaN different bits (the digest canonicalises NaN).
const FAULT_GOLDEN: u64 = 0xc6d7_be33_962c_6485;

#[test]
fn a_replication_that_faults_has_a_pinned_digest() {
    let mut params = params_every(500);
    params.expert.critic_lr = 1e300;
    let inits = [crate::common::init(0, imsim_systems::Condition::Tp, 0.05, 0, 3000)];
    let (outcomes, _, batch) = run(&params, &inits, false);
    let (trial, what) = outcomes[0].fault.expect("the replication faults");
    assert!(trial < 3000, "it stopped early, at trial {trial} ({what})");
    let nans: usize = batch
        .worlds()
        .flat_map(|w| {
            let mut q = w.try_query::<&imsim_systems::components::Experts>().unwrap();
            q.iter(w)
                .map(|e| e.0.iter().flat_map(|x| x.critic).filter(|c| c.is_nan()).count())
                .collect::<Vec<_>>()
        })
        .sum();
    assert!(nans > 0, "the faulted state holds a NaN (what the canonicalisation is for)");
    if std::env::var_os("IMSIM_PRINT_GOLDEN").is_some() {
        println!("fault at trial {trial} ({what}): 0x{:016x}", outcomes[0].digest);
    }
    assert_eq!(outcomes[0].digest, FAULT_GOLDEN, "results changed: see this file's header");
}
