//! The golden test: a fixed short run whose per-replication digests are
//! committed here. A change of any digest is a change of results: make it
//! only on purpose, say why in the commit, and regenerate the table with
//!     IMSIM_PRINT_GOLDEN=1 cargo test golden -- --nocapture

use crate::common::{mixed, params_every, run};

/// (condition, replication) → digest of the final state and evaluation record
/// after 3,000 trials, master seed 1, η_p = 0.05, evaluations every 500 trials.
const GOLDEN: [(&str, u32, u64); 14] = [
    ("sap", 0, 0xe09f3959bec8ce56),
    ("sap", 1, 0xfb0e203807661ad3),
    ("sp", 0, 0xc389a7b1aa559e5b),
    ("sp", 1, 0x6682309a4a3c8446),
    ("sap-td", 0, 0x5cbbca0da75a9940),
    ("sap-td", 1, 0x1264d16a591594ce),
    ("sp-td", 0, 0xca6dcd46859458f6),
    ("sp-td", 1, 0x732885cdaf76a98d),
    ("tp", 0, 0x81de02b3eb29f7f9),
    ("tp", 1, 0x016784bdde30e2a8),
    ("random", 0, 0xa42c7b44f6a591c0),
    ("random", 1, 0x6506f8340b453570),
    ("tp-pi", 0, 0x05643ca45642bf18),
    ("tp-pi", 1, 0xbe311b1257ebcdba),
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
