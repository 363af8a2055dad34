//! The golden test: a fixed short run whose per-replication digests are
//! committed here. A change of any digest is a change of results: make it
//! only on purpose, say why in the commit, and regenerate the table with
//!     IMSIM_PRINT_GOLDEN=1 cargo test golden -- --nocapture

use crate::common::{mixed, params_every, run};
use imsim_systems::simd::Isa;

/// (condition, replication) → digest of the final state and evaluation record
/// after 3,000 trials, master seed 1, η_p = 0.05, evaluations every 500 trials.
/// (Re-taken once by issue 22: every evaluation trial draws from a stream of
/// its own, keyed by (replication, evaluation, task, trial), in place of one
/// evaluation stream per replication; no training draw moved, every
/// competence record did, and the state holds the key instead of a stream.)
const GOLDEN: [(&str, u32, u64); 14] = [
    ("sap", 0, 0xf6a346752fbe4f51),
    ("sap", 1, 0x16703d53be29f72e),
    ("sp", 0, 0x60f71a0b939ae749),
    ("sp", 1, 0x83d5841d0ae030c9),
    ("sap-td", 0, 0x84c78f05252d8790),
    ("sap-td", 1, 0xb28682dfa31188ef),
    ("sp-td", 0, 0x6d05a1248bb33f79),
    ("sp-td", 1, 0x4414d3328442e6ca),
    ("tp", 0, 0x4ba8d0ec34c009c6),
    ("tp", 1, 0x63a7da30f133b619),
    ("random", 0, 0x05c110dff7998cc8),
    ("random", 1, 0x8442d76ab6cc68e9),
    ("tp-pi", 0, 0x81e4a825732a4499),
    ("tp-pi", 1, 0x950235a4088beb26),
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
    assert!(isas.contains(&Isa::BASELINE), "the baseline form runs everywhere");
    for isa in isas {
        let (outcomes, _, _) = isa.with(|| run(&params_every(500), &inits, false));
        let got: Vec<u64> = outcomes.iter().map(|o| o.digest).collect();
        assert_eq!(got, want, "results on {isa} differ from the golden table");
    }
}

/// A replication made to fault on purpose (a learning rate so large that a
/// critic weight overflows, then `inf - inf` makes a NaN): its digest is
/// pinned, so it must be the same on every instruction set, although x86
/// and aarch64 give that NaN different bits (the digest canonicalises NaN).
const FAULT_GOLDEN: u64 = 0x473b_66a3_4464_8fea;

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
