//! The layering of `src/`: the modules of the `imsim` crate import each
//! other without a circle, and nothing imports from `commands/` (the thin
//! layer over the job layer). Read from the sources: every `crate::<module>`
//! outside comments and unit tests is an edge from the file's top-level module.

use crate::common::files_under;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Top-level module → the top-level modules it names.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in files_under(&src).into_iter().filter(|f| f.extension().is_some_and(|e| e == "rs")) {
        let rel = file.strip_prefix(&src).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_string_lossy().to_string();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "lib" || module == "main" {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or_default();
        let targets = edges.entry(module.clone()).or_default();
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for (i, _) in line.match_indices("crate::") {
                let name: String =
                    line[i + 7..].chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
                // `crate::out!`/`crate::outln!` are macros (print.rs), not modules.
                let is_macro = line[i + 7 + name.len()..].starts_with('!');
                if !name.is_empty() && name != module && !is_macro {
                    targets.insert(name);
                }
            }
        }
    }
    edges
}

/// Every module reachable from `from`.
fn reachable(edges: &BTreeMap<String, BTreeSet<String>>, from: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![from.to_string()];
    while let Some(m) = stack.pop() {
        for next in edges.get(&m).into_iter().flatten() {
            if seen.insert(next.clone()) {
                stack.push(next.clone());
            }
        }
    }
    seen
}

#[test]
fn src_has_no_import_circle_and_nothing_imports_commands() {
    let edges = imports();
    assert!(edges.len() > 15, "read the modules of src/: {:?}", edges.keys());
    assert!(edges["job"].contains("runner"), "the reader sees imports: {:?}", edges["job"]);
    for (module, targets) in &edges {
        assert!(!targets.contains("commands"), "{module} imports from commands/");
        for target in targets {
            assert!(
                !reachable(&edges, target).contains(module),
                "import circle: {module} → {target} → … → {module}"
            );
        }
    }
}
