//! The layering of both crates, read from their sources: the folders of
//! `src/` in one order ([`LAYERS`]) that every import follows downward, no
//! import circle between any two files, nothing imports from
//! `src/commands/`, and a README of at most 250 lines whose map names
//! every folder once.
//!
//! A file's imports are the paths it names outside comments and unit tests:
//! `crate::…`, `super::…`, `self::…` and its child modules' names, in `use`
//! trees and in code, and `crate::name!` macros (to the file that exports
//! them). A path leads to the deepest file module it names, through the
//! `pub use` re-exports of a module. A `pub use` is an import of its own
//! file only if the file's code uses the name; `mod` declarations are not.

use crate::common::{code_of, files_under};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The folders of `src/` from the bottom up (a top-level file such as
/// `error.rs` counts as a folder of its own; the crate root, `lib.rs`, is
/// above them all). A file may import from its own folder and from the
/// folders of lower layers only: never upward, never sideways within a
/// layer. A new folder gets its place here.
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["console"],
    &["outdir"],
    &["config"],
    &["runner"],
    &["log"],
    &["live", "table", "experiment"],
    &["report"],
    &["job"],
    &["cli"],
    &["commands"],
];

/// The layer of the folder holding `module` (the crate root above every layer).
fn layer(module: &Module) -> Option<usize> {
    match module.first() {
        None => Some(LAYERS.len()),
        Some(folder) => LAYERS.iter().position(|l| l.contains(&folder.as_str())),
    }
}

/// Every import of `edges` that does not point to a lower layer (or within
/// its own folder), as "file → file (folder is in layer i, folder in j)".
fn upward(krate: &Crate, edges: &BTreeMap<Module, BTreeSet<Module>>) -> Vec<String> {
    let folder = |m: &Module| m.first().cloned().unwrap_or_default();
    let mut found = Vec::new();
    for (from, targets) in edges {
        for to in targets.iter().filter(|t| folder(t) != folder(from)) {
            let (a, b) = (layer(from), layer(to));
            if !matches!((a, b), (Some(a), Some(b)) if b < a) {
                found.push(format!(
                    "{} → {} ({} is in layer {a:?}, {} in layer {b:?})",
                    krate.file(from),
                    krate.file(to),
                    folder(from),
                    folder(to)
                ));
            }
        }
    }
    found
}

/// A module path inside one crate (`["log", "writer"]`; the root is `[]`).
type Module = Vec<String>;

/// One crate's files, their code and what they import.
struct Crate {
    /// The crate's folder (`src`, `systems`).
    name: &'static str,
    /// Module → its file, relative to the crate's folder.
    files: BTreeMap<Module, PathBuf>,
    /// Module → its code (comments and unit tests left out).
    code: BTreeMap<Module, String>,
    /// Module → (name → the absolute path its `pub use` re-exports).
    reexports: BTreeMap<Module, BTreeMap<String, Module>>,
    /// Exported macro name → the module defining it.
    macros: BTreeMap<String, Module>,
}

/// The module a file of the crate's folder is (`None` for a binary's root).
fn module_of(rel: &Path) -> Option<Module> {
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().to_string()).collect();
    let last = parts.pop()?;
    let stem = last.strip_suffix(".rs")?;
    match stem {
        "main" if parts.is_empty() => return None,
        "lib" if parts.is_empty() => {}
        "mod" => {}
        stem => parts.push(stem.to_string()),
    }
    Some(parts)
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Every `use` statement of `code`: (is `pub`, its tree with no space
/// but the one around `as`), and the code with them taken out.
fn use_statements(code: &str) -> (Vec<(bool, String)>, String) {
    let mut uses = Vec::new();
    let mut rest = String::new();
    let mut at = 0;
    while let Some(i) = code[at..].find("use ").map(|i| at + i) {
        // A statement: at the start of its line, after nothing but `pub`.
        let line_start = code[..i].rfind('\n').map_or(0, |n| n + 1);
        let before = code[line_start..i].trim();
        let statement =
            before.is_empty() || before == "pub" || before.starts_with("pub(") && before.ends_with(')');
        let Some(end) = code[i..].find(';').map(|e| i + e) else { break };
        if !statement {
            rest.push_str(&code[at..i + 4]);
            at = i + 4;
            continue;
        }
        let public = !before.is_empty();
        let words: Vec<&str> = code[i + 4..end].split_whitespace().collect();
        let tree = words.join(" ");
        let tree = ["::", "{", "}", ","]
            .iter()
            .fold(tree, |t, p| t.replace(&format!(" {p}"), p).replace(&format!("{p} "), p));
        uses.push((public, tree));
        rest.push_str(&code[at..i]);
        at = end + 1;
    }
    rest.push_str(&code[at..]);
    (uses, rest)
}

/// The paths of a `use` tree (`a::{b, c::{d, e as f}, self}`), each with
/// the name it binds.
fn expand(tree: &str) -> Vec<(Vec<String>, String)> {
    fn walk(prefix: &[String], tree: &str, out: &mut Vec<(Vec<String>, String)>) {
        if let Some(open) = tree.find('{') {
            let head: Vec<String> =
                tree[..open].split("::").filter(|s| !s.is_empty()).map(str::to_string).collect();
            let prefix = [prefix, &head].concat();
            let inner = &tree[open + 1..tree.len() - 1];
            let (mut depth, mut start) = (0, 0);
            for (i, c) in inner.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        walk(&prefix, &inner[start..i], out);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            if start < inner.len() {
                walk(&prefix, &inner[start..], out);
            }
            return;
        }
        let (path, alias) = match tree.split_once(" as ") {
            Some((p, a)) => (p.to_string(), Some(a.to_string())),
            None => (tree.to_string(), None),
        };
        let segments: Vec<String> = path.split("::").filter(|s| !s.is_empty()).map(str::to_string).collect();
        if segments.is_empty() || segments == ["*"] {
            return;
        }
        let full = [prefix, &segments].concat();
        let full: Vec<String> =
            if full.last().is_some_and(|s| s == "self") { full[..full.len() - 1].to_vec() } else { full };
        let name = alias.unwrap_or_else(|| full.last().cloned().unwrap_or_default());
        out.push((full.into_iter().filter(|s| s != "*").collect(), name));
    }
    let mut out = Vec::new();
    walk(&[], tree, &mut out);
    out
}

/// The paths in code that start with `crate`, `super`, `self` or one of
/// `roots` (child modules, names a `use` bound), each with whether it names
/// a macro (`…!`).
fn code_paths(code: &str, roots: &[String]) -> Vec<(Vec<String>, bool)> {
    let mut paths = Vec::new();
    let chars: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let boundary = i == 0 || !(is_ident(chars[i - 1]) || chars[i - 1] == ':' || chars[i - 1] == '$');
        if !boundary || !is_ident(chars[i]) {
            i += 1;
            continue;
        }
        let mut segments = Vec::new();
        let mut j = i;
        loop {
            let start = j;
            while j < chars.len() && is_ident(chars[j]) {
                j += 1;
            }
            segments.push(chars[start..j].iter().collect::<String>());
            if j + 2 < chars.len() && chars[j] == ':' && chars[j + 1] == ':' && is_ident(chars[j + 2]) {
                j += 2;
            } else {
                break;
            }
        }
        let first = segments[0].as_str();
        let rooted = matches!(first, "crate" | "super" | "self") || roots.iter().any(|c| c == first);
        if rooted && segments.len() > 1 {
            paths.push((segments, chars.get(j) == Some(&'!')));
        }
        i = j.max(i + 1);
    }
    paths
}

impl Crate {
    fn read(name: &'static str) -> Crate {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(name);
        let mut files = BTreeMap::new();
        let mut code = BTreeMap::new();
        let mut macros = BTreeMap::new();
        for file in files_under(&root).into_iter().filter(|f| f.extension().is_some_and(|e| e == "rs")) {
            let rel = file.strip_prefix(&root).unwrap().to_path_buf();
            let Some(module) = module_of(&rel) else { continue };
            let text = std::fs::read_to_string(&file).unwrap();
            let mut lines = text.lines();
            while let Some(line) = lines.next() {
                if line.trim() == "#[macro_export]" {
                    let def = lines.find(|l| l.contains("macro_rules!")).unwrap_or_default();
                    let name: String = def
                        .split("macro_rules!")
                        .nth(1)
                        .unwrap_or_default()
                        .trim()
                        .chars()
                        .take_while(|c| is_ident(*c))
                        .collect();
                    macros.insert(name, module.clone());
                }
            }
            code.insert(module.clone(), code_of(&text));
            files.insert(module, rel);
        }
        let mut krate = Crate { name, files, code, reexports: BTreeMap::new(), macros };
        let mut reexports = BTreeMap::new();
        for (module, code) in &krate.code {
            let (uses, _) = use_statements(code);
            let mut names = BTreeMap::new();
            for (public, tree) in uses.iter().filter(|(p, _)| *p) {
                let _ = public;
                for (path, bound) in expand(tree) {
                    if let Some(abs) = krate.absolute(module, &path) {
                        names.insert(bound, abs);
                    }
                }
            }
            reexports.insert(module.clone(), names);
        }
        krate.reexports = reexports;
        krate
    }

    /// Whether `module` is a folder's `mod.rs` or the crate root.
    fn is_folder(&self, module: &Module) -> bool {
        module.is_empty() || self.files.get(module).is_some_and(|f| f.ends_with("mod.rs"))
    }

    /// The child modules `module` declares (the names a path may start with).
    fn children(&self, module: &Module) -> Vec<String> {
        self.files
            .keys()
            .filter(|m| m.len() == module.len() + 1 && m.starts_with(module))
            .map(|m| m.last().unwrap().clone())
            .collect()
    }

    /// `path` as seen from `module`, made absolute; `None` for a path into
    /// another crate.
    fn absolute(&self, module: &Module, path: &[String]) -> Option<Module> {
        let first = path.first()?;
        let mut abs: Module = match first.as_str() {
            "crate" => Vec::new(),
            "self" => module.clone(),
            "super" => {
                let mut m = module.clone();
                let mut rest = path;
                while rest.first().is_some_and(|s| s == "super") {
                    m.pop();
                    rest = &rest[1..];
                }
                return Some([m, rest.to_vec()].concat());
            }
            child if self.children(module).iter().any(|c| c == child) => {
                return Some([module.clone(), path.to_vec()].concat());
            }
            _ => return None,
        };
        abs.extend(path[1..].iter().cloned());
        Some(abs)
    }

    /// The file module an absolute path leads to: the deepest module it
    /// names, or where that module's `pub use` of the next name leads.
    fn resolve(&self, path: &[String], depth: usize) -> Option<Module> {
        let n = (0..=path.len()).rev().find(|&n| self.files.contains_key(&path[..n]))?;
        let module = path[..n].to_vec();
        if n < path.len()
            && depth < 8
            && let Some(target) = self.reexports.get(&module).and_then(|r| r.get(&path[n]))
        {
            let onward = [target.clone(), path[n + 1..].to_vec()].concat();
            if let Some(found) = self.resolve(&onward, depth + 1) {
                return Some(found);
            }
        }
        Some(module)
    }

    /// File module → the file modules it imports.
    fn imports(&self) -> BTreeMap<Module, BTreeSet<Module>> {
        let mut edges = BTreeMap::new();
        for (module, code) in &self.code {
            let (uses, rest) = use_statements(code);
            let mut roots = if self.is_folder(module) { self.children(module) } else { Vec::new() };
            let mut bound: BTreeMap<String, Module> = BTreeMap::new();
            let mut absolute: Vec<Module> = Vec::new();
            for (public, tree) in &uses {
                for (path, name) in expand(tree) {
                    let Some(abs) = self.absolute(module, &path) else { continue };
                    let used = rest.split(|c: char| !is_ident(c)).any(|w| w == name);
                    if !public || used {
                        absolute.push(abs.clone());
                    }
                    roots.push(name.clone());
                    bound.insert(name, abs);
                }
            }
            let mut targets = BTreeSet::new();
            for (path, is_macro) in code_paths(&rest, &roots) {
                if is_macro && path.len() == 2 && path[0] == "crate" {
                    targets.extend(self.macros.get(&path[1]).cloned());
                } else if let Some(abs) = bound.get(&path[0]).filter(|_| !is_macro) {
                    absolute.push([abs.clone(), path[1..].to_vec()].concat());
                } else if !is_macro {
                    absolute.extend(self.absolute(module, &path));
                }
            }
            for abs in absolute {
                targets.extend(self.resolve(&abs, 0));
            }
            targets.remove(module);
            edges.insert(module.clone(), targets);
        }
        edges
    }

    /// `src/log/writer.rs` for `["log", "writer"]`.
    fn file(&self, module: &Module) -> String {
        format!("{}/{}", self.name, self.files[module].display())
    }
}

/// The circles of `edges`: every strongly connected set of more than one
/// module (Tarjan), each in a stable order.
fn circles(edges: &BTreeMap<Module, BTreeSet<Module>>) -> Vec<Vec<Module>> {
    struct Walk<'a> {
        edges: &'a BTreeMap<Module, BTreeSet<Module>>,
        index: BTreeMap<Module, usize>,
        low: BTreeMap<Module, usize>,
        stack: Vec<Module>,
        found: Vec<Vec<Module>>,
    }
    fn visit(w: &mut Walk, v: &Module) {
        let i = w.index.len();
        w.index.insert(v.clone(), i);
        w.low.insert(v.clone(), i);
        w.stack.push(v.clone());
        for next in w.edges.get(v).into_iter().flatten() {
            if !w.index.contains_key(next) {
                visit(w, next);
                let low = w.low[v].min(w.low[next]);
                w.low.insert(v.clone(), low);
            } else if w.stack.contains(next) {
                let low = w.low[v].min(w.index[next]);
                w.low.insert(v.clone(), low);
            }
        }
        if w.low[v] == w.index[v] {
            let at = w.stack.iter().position(|m| m == v).unwrap();
            let mut set = w.stack.split_off(at);
            if set.len() > 1 {
                set.sort();
                w.found.push(set);
            }
        }
    }
    let mut w =
        Walk { edges, index: BTreeMap::new(), low: BTreeMap::new(), stack: Vec::new(), found: Vec::new() };
    for v in edges.keys() {
        if !w.index.contains_key(v) {
            visit(&mut w, v);
        }
    }
    w.found
}

fn m(path: &str) -> Module {
    path.split('/').filter(|s| !s.is_empty()).map(str::to_string).collect()
}

#[test]
fn the_reader_sees_imports_of_every_kind() {
    let src = Crate::read("src");
    let edges = src.imports();
    assert!(edges.len() > 40, "read the files of src/: {:?}", edges.keys());
    let of = |module: &str| &edges[&m(module)];
    // `use crate::…` in a tree, `super::…`, a bare child path, a re-export
    // followed to its file, a macro, and a path in code.
    assert!(of("job").contains(&m("runner/checkpoint")), "{:?}", of("job"));
    assert!(of("job/run").contains(&m("job/execution")), "{:?}", of("job/run"));
    assert!(of("log/read").contains(&m("log")), "super::METADATA_NAME: {:?}", of("log/read"));
    assert!(of("job/run").contains(&m("log/resume")), "log::opener, re-exported: {:?}", of("job/run"));
    assert!(of("commands/plot").contains(&m("console/print")), "crate::outln!: {:?}", of("commands/plot"));
    assert!(of("log").contains(&m("outdir/layout")), "crate::outdir::layout::log_file: {:?}", of("log"));
    // Re-exports alone are no import of their file.
    assert!(!of("log").contains(&m("log/writer")), "log/mod.rs only re-exports: {:?}", of("log"));
    // The layer check finds an upward import when there is one (outdir/
    // importing job/), and a sideways one within a layer (table/ importing live/).
    let mut up = edges.clone();
    up.get_mut(&m("outdir")).unwrap().insert(m("job/shard"));
    up.get_mut(&m("table/source")).unwrap().insert(m("live/board"));
    let found = upward(&src, &up);
    assert!(found.iter().any(|f| f.starts_with("src/outdir/mod.rs → src/job/shard.rs")), "{found:?}");
    assert!(found.iter().any(|f| f.starts_with("src/table/source.rs → src/live/board.rs")), "{found:?}");
    // The checker finds a circle when there is one.
    let mut circular = edges.clone();
    circular.get_mut(&m("log")).unwrap().insert(m("log/writer"));
    assert!(circles(&circular).iter().any(|c| c.contains(&m("log")) && c.contains(&m("log/writer"))));
}

#[test]
fn every_import_of_src_points_down_the_layers() {
    let src = Crate::read("src");
    let unplaced: BTreeSet<String> =
        src.files.keys().filter(|m| layer(m).is_none()).filter_map(|m| m.first().cloned()).collect();
    assert!(unplaced.is_empty(), "folders of src/ without a place in LAYERS: {unplaced:?}");
    let found = upward(&src, &src.imports());
    assert!(found.is_empty(), "imports that do not point down the layers:\n{}", found.join("\n"));
}

#[test]
fn no_two_files_import_each_other_in_either_crate_and_nothing_imports_commands() {
    for name in ["src", "systems"] {
        let krate = Crate::read(name);
        let edges = krate.imports();
        if let Some(set) = circles(&edges).first() {
            let files: Vec<String> = set.iter().map(|f| krate.file(f)).collect();
            let inner: Vec<String> = set
                .iter()
                .flat_map(|a| {
                    edges[a]
                        .iter()
                        .filter(|b| set.contains(b))
                        .map(|b| format!("{} → {}", krate.file(a), krate.file(b)))
                })
                .collect();
            panic!("import circle among {}: {}", files.join(", "), inner.join("; "));
        }
        for (module, targets) in &edges {
            let commands = m("commands");
            let outside = !module.starts_with(&commands) && !module.is_empty();
            if let Some(t) =
                targets.iter().find(|t| t.starts_with(&commands)).filter(|_| outside && name == "src")
            {
                panic!("{} imports {}: nothing below the commands may", krate.file(module), krate.file(t));
            }
        }
    }
}

#[test]
fn the_readme_is_a_front_door_whose_map_names_every_folder_once() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(lines <= 250, "README.md has {lines} lines (at most 250: details go to docs/)");
    let mut rows: Vec<String> = readme
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once('`').map(|(path, _)| path.to_string()))
        .filter(|path| path.ends_with('/'))
        .collect();
    let listed = rows.len();
    rows.sort();
    rows.dedup();
    assert_eq!(rows.len(), listed, "a folder has two rows in the README's map");
    let mut folders = BTreeSet::new();
    for crate_dir in ["src", "systems"] {
        folders.insert(format!("{crate_dir}/"));
        for file in files_under(&root.join(crate_dir)) {
            let mut dir = file.parent().unwrap().to_path_buf();
            while dir != root.join(crate_dir) && dir.starts_with(root.join(crate_dir)) {
                folders.insert(format!("{}/", dir.strip_prefix(root).unwrap().display()));
                dir.pop();
            }
        }
    }
    for entry in std::fs::read_dir(root).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if path.is_dir()
            && !name.starts_with('.')
            && name != "target"
            && !folders.contains(&format!("{name}/"))
        {
            folders.insert(format!("{name}/"));
        }
    }
    let rows: BTreeSet<String> = rows.into_iter().collect();
    let missing: Vec<&String> = folders.difference(&rows).collect();
    let stale: Vec<&String> = rows.difference(&folders).collect();
    assert!(
        missing.is_empty() && stale.is_empty(),
        "README map: folders without a row {missing:?}, rows without a folder {stale:?}"
    );
}
