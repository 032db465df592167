//! The crate's modules depend on each other in one direction: no two files of the library import
//! each other, directly or round a longer loop, the window (`src/app/`: its views take the
//! `Workbench` and their own flow state, never the `App` that holds them) and the command line
//! (`src/cli/`) included. Only `lib.rs` and `main.rs` (the binary's own crate root) are left out.
//! A file and its own parent or child modules do not count (a `mod.rs` declares its children, and
//! they use its shared items), but a name a `mod.rs` re-exports (`pub use app::App`) counts as the
//! file that defines it, so a re-export cannot hide a loop.
//! No pair is exempt: the parameter types the effects read sit below the registry
//! (`model::param_def`), and the full table is assembled above both (`model::params`).
//!
//! The paths are read from the source text: `use` trees (braces expanded) and inline paths starting
//! with `crate::` or `super::`, resolved to the deepest module file they name. Inline test modules
//! at the end of a file are left out (their `super` is the file itself).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Module path of a file: src/analysis/fit/mod.rs -> [analysis, fit].
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut v: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    if v.last().is_some_and(|l| l == "mod" || l == "lib") {
        v.pop();
    }
    v
}

/// Expand a `use` tree's braces: "super::{a::X, b::{Y, Z}}" -> ["super::a::X", "super::b::Y", "super::b::Z"].
fn expand(tree: &str) -> Vec<String> {
    let tree: String = tree.chars().filter(|c| !c.is_whitespace()).collect();
    let Some(open) = tree.find('{') else { return vec![tree] };
    let close = tree.rfind('}').unwrap_or(tree.len());
    if close <= open {
        return vec![tree];
    }
    let (prefix, inner) = (&tree[..open], &tree[open + 1..close]);
    let (mut parts, mut depth, mut start) = (Vec::new(), 0, 0);
    for (i, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    parts.into_iter().filter(|p| !p.is_empty()).flat_map(|p| expand(&format!("{prefix}{p}"))).collect()
}

/// Every `crate::`/`super::` path in a file's (non-test) text, as absolute segments.
fn paths_in(text: &str, module: &[String]) -> Vec<Vec<String>> {
    let text = text.split("#[cfg(test)]\nmod tests").next().unwrap_or(text);
    let text: String = text.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
    let mut raw = Vec::new();
    // `use` statements (possibly spanning lines).
    let mut rest = text.as_str();
    while let Some(i) = rest.find("use ") {
        let boundary = i == 0 || !rest.as_bytes()[i - 1].is_ascii_alphanumeric() && rest.as_bytes()[i - 1] != b'_';
        let after = &rest[i + 4..];
        let end = after.find(';').unwrap_or(after.len());
        if boundary {
            raw.extend(expand(&after[..end]));
        }
        rest = &after[end.min(after.len())..];
    }
    // Inline paths.
    let bytes = text.as_bytes();
    for start in ["crate::", "super::"] {
        for (i, _) in text.match_indices(start) {
            if i > 0 && (bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_' || bytes[i - 1] == b':') {
                continue;
            }
            let end = text[i..].find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).map_or(text.len(), |e| i + e);
            raw.push(text[i..end].to_string());
        }
    }
    let mut out = Vec::new();
    for p in raw {
        let segs: Vec<&str> = p.split("::").filter(|s| !s.is_empty()).collect();
        let mut abs: Vec<String>;
        let mut k = 0;
        if segs.first() == Some(&"crate") {
            abs = Vec::new();
            k = 1;
        } else if segs.first() == Some(&"super") {
            // The module `super` names: the parent of this module (a mod.rs is its directory's module).
            abs = module.to_vec();
            while segs.get(k) == Some(&"super") {
                abs.pop();
                k += 1;
            }
        } else {
            continue;
        }
        abs.extend(segs[k..].iter().map(|s| s.to_string()));
        out.push(abs);
    }
    out
}

/// The names a module re-exports (`pub use child::{A, B as C};`), each with the absolute path it
/// stands for. Paths relative to the module itself (`pub use app::App` in a mod.rs) are resolved
/// against it.
fn reexports_in(text: &str, module: &[String]) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    for head in ["pub use ", "pub(crate) use ", "pub(super) use "] {
        let mut rest = text;
        while let Some(i) = rest.find(head) {
            let after = &rest[i + head.len()..];
            let end = after.find(';').unwrap_or(after.len());
            for p in expand(&after[..end].replace(" as ", "@")) {
                let (path, name) = match p.split_once('@') {
                    Some((path, alias)) => (path.to_string(), alias.to_string()),
                    None => (p.clone(), p.rsplit("::").next().unwrap_or("").to_string()),
                };
                if name == "self" || name == "*" || name.is_empty() {
                    continue;
                }
                let segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
                let mut abs: Vec<String> = match segs.first() {
                    Some(&"crate") => Vec::new(),
                    Some(&"super") => {
                        let mut m = module.to_vec();
                        m.pop();
                        m
                    }
                    _ => module.to_vec(),
                };
                let skip = usize::from(matches!(segs.first(), Some(&"crate") | Some(&"super")));
                abs.extend(segs[skip..].iter().map(|s| s.to_string()));
                out.push((name, abs));
            }
            rest = &after[end.min(after.len())..];
        }
    }
    out
}

/// A path with every re-exported name replaced by what it stands for.
fn resolve(mut p: Vec<String>, reexports: &BTreeMap<Vec<String>, Vec<String>>) -> Vec<String> {
    for _ in 0..8 {
        let Some(n) = (1..=p.len()).rev().find(|&n| reexports.contains_key(&p[..n])) else { break };
        let mut r = reexports[&p[..n]].clone();
        r.extend(p[n..].iter().cloned());
        if r == p {
            break;
        }
        p = r;
    }
    p
}

#[test]
fn no_two_modules_import_each_other() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let modules: BTreeMap<Vec<String>, PathBuf> = files.iter().map(|f| (module_of(&src, f), f.clone())).collect();
    let skip = |m: &[String]| m.is_empty() || m[0] == "main";
    let mut reexports = BTreeMap::new();
    for (m, f) in &modules {
        let text = std::fs::read_to_string(f).unwrap();
        for (name, target) in reexports_in(&text, m) {
            let mut key = m.clone();
            key.push(name);
            if key != target {
                reexports.insert(key, target);
            }
        }
    }
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (m, f) in &modules {
        if skip(m) {
            continue;
        }
        let text = std::fs::read_to_string(f).unwrap();
        for p in paths_in(&text, m) {
            let p = resolve(p, &reexports);
            // The deepest module file the path names.
            let Some(target) = (1..=p.len()).rev().map(|n| p[..n].to_vec()).find(|c| modules.contains_key(c)) else { continue };
            let related = target.starts_with(m) || m.starts_with(&target);
            if !related && !skip(&target) {
                edges.entry(m.clone()).or_default().insert(target);
            }
        }
    }
    // A cycle: some module reaches itself.
    let mut cycles = Vec::new();
    for start in edges.keys() {
        let mut stack = vec![(start.clone(), vec![start.join("::")])];
        let mut seen = BTreeSet::new();
        while let Some((m, path)) = stack.pop() {
            for n in edges.get(&m).into_iter().flatten() {
                if n == start {
                    cycles.push(path.iter().chain([&start.join("::")]).cloned().collect::<Vec<_>>().join(" -> "));
                } else if seen.insert(n.clone()) {
                    stack.push((n.clone(), path.iter().cloned().chain([n.join("::")]).collect()));
                }
            }
        }
    }
    cycles.sort();
    cycles.dedup();
    assert!(edges.len() > 30, "the scan found the modules ({} with imports)", edges.len());
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
    assert!(edges.keys().any(|m| m[0] == "app"), "the window's files are scanned");
}

#[test]
fn the_scanner_sees_a_cycle() {
    // The scanner itself: two sibling files naming each other are found.
    let a = paths_in("use super::b::{X, y::Z};\nfn f() { super::c::g(); }", &["m".into(), "a".into()]);
    assert!(a.contains(&vec!["m".to_string(), "b".into(), "X".into()]));
    assert!(a.contains(&vec!["m".to_string(), "b".into(), "y".into(), "Z".into()]));
    assert!(a.contains(&vec!["m".to_string(), "c".into(), "g".into()]));
    // A re-export is seen through: `super::App` in m/v.rs names m/app.rs when m/mod.rs says
    // `pub use app::App`.
    let m = vec!["m".to_string()];
    let r: BTreeMap<_, _> =
        reexports_in("pub use app::{App, Config as Cfg};", &m).into_iter().map(|(n, t)| ([m.clone(), vec![n]].concat(), t)).collect();
    let seen = paths_in("use super::App;", &["m".into(), "v".into()]);
    assert_eq!(resolve(seen[0].clone(), &r), vec!["m".to_string(), "app".into(), "App".into()]);
    assert_eq!(r[&vec!["m".to_string(), "Cfg".into()]], vec!["m".to_string(), "app".into(), "Config".into()]);
}
