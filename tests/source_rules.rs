//! Rules about what the source holds, read from it: no file over 600
//! lines, `unsafe` only in `systems/simd` and the benches' one CPU-clock
//! call, and stderr written by `console/` alone (issue 34: one writer of a
//! person's lines).

use crate::common::{code_of, files_under};
use std::path::{Path, PathBuf};

#[test]
fn no_source_file_is_over_600_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for dir in ["src", "systems", "tests", "benches"] {
        for file in
            files_under(&root.join(dir)).into_iter().filter(|f| f.extension().is_some_and(|e| e == "rs"))
        {
            let lines = std::fs::read_to_string(&file).unwrap().lines().count();
            assert!(
                lines <= 600,
                "{} has {lines} lines: split it",
                file.strip_prefix(root).unwrap().display()
            );
        }
    }
}

#[test]
fn only_simd_and_the_benches_cpu_clock_hold_unsafe_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let lib = std::fs::read_to_string(root.join("src/lib.rs")).unwrap();
    assert!(lib.contains("#![forbid(unsafe_code)]"), "src/lib.rs forbids unsafe code");
    let systems = std::fs::read_to_string(root.join("systems/lib.rs")).unwrap();
    assert!(systems.contains("#![deny(unsafe_code)]"), "systems/lib.rs denies unsafe code");
    let allows: Vec<PathBuf> = files_under(&root.join("systems"))
        .into_iter()
        .filter(|f| std::fs::read_to_string(f).is_ok_and(|t| code_of(&t).contains("allow(unsafe_code)")))
        .collect();
    let allowed = |f: &PathBuf| f.ends_with("systems/lib.rs") || f.ends_with("systems/simd/mod.rs");
    assert!(allows.iter().all(allowed), "unsafe code allowed outside simd: {allows:?}");
    // The benches: each denies it, and only the one libc call of
    // `common::process_cpu_ns` (the process's CPU clock) is allowed it.
    for bench in
        files_under(&root.join("benches")).into_iter().filter(|f| f.extension().is_some_and(|e| e == "rs"))
    {
        let code = code_of(&std::fs::read_to_string(&bench).unwrap());
        if bench.ends_with("common/mod.rs") {
            assert_eq!(code.matches("allow(unsafe_code)").count(), 1, "{}", bench.display());
            assert_eq!(code.matches("unsafe {").count(), 1, "{}: one unsafe block", bench.display());
            assert!(!code.contains("extern \"C\""), "{}: no hand-written FFI", bench.display());
        } else {
            assert!(code.contains("#![deny(unsafe_code)]"), "{} denies unsafe code", bench.display());
            assert!(!code.contains("allow(unsafe_code)"), "{} allows unsafe code", bench.display());
        }
    }
}

/// `console/notice.rs` writes a person's lines, `console/progress.rs` the bar: nothing else does.
#[test]
fn only_the_console_writes_to_stderr() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let writes = |f: &PathBuf| {
        ["eprint", "stderr()"].iter().any(|w| code_of(&std::fs::read_to_string(f).unwrap()).contains(w))
    };
    let files = ["src", "python/src"].iter().flat_map(|dir| files_under(&root.join(dir)));
    let writers: Vec<PathBuf> =
        files.filter(|f| !f.starts_with(root.join("src/console")) && writes(f)).collect();
    assert!(writers.is_empty(), "stderr written outside src/console (use console::notice): {writers:?}");
}
