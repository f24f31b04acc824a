//! The shape of the code, checked: no import circles between the files of a
//! crate, no function longer than 120 lines of code outside tests, and the
//! world independent of the agent crate (both open their sessions through
//! `scentswarm-net`). Clippy's `too_many_lines` misses functions whose body is
//! an `async` block, so the length is counted here too.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library and binary sources of the workspace's crates, by crate.
const CRATES: [&str; 7] = [
    "common/model/src",
    "common/protocol/src",
    "common/net/src",
    "world/records/src",
    "world/src",
    "agent/src",
    "deploy/src",
];
const MAX_FN_LINES: usize = 120;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("source directory").flatten() {
        let p = entry.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// A file's module path in its crate (`node::clock`; the crate root is "").
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("inside the crate");
    let mut parts: Vec<String> = rel
        .with_extension("")
        .iter()
        .map(|c| c.to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts.join("::")
}

/// The code of a file before its tests, without comment lines.
fn code(file: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(file).expect("readable source");
    let before_tests = text.split("#[cfg(test)]").next().unwrap_or_default();
    before_tests
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .map(str::to_string)
        .collect()
}

/// The modules of the same crate that `lines` (of module `me`) name through
/// `crate::` or `super::` paths.
fn uses(me: &str, lines: &[String], modules: &BTreeSet<String>) -> BTreeSet<String> {
    let parent = me.rsplit_once("::").map_or("", |(p, _)| p);
    let mut out = BTreeSet::new();
    for line in lines {
        for (prefix, base) in [("crate::", ""), ("super::", parent)] {
            for (at, _) in line.match_indices(prefix) {
                let rest = &line[at + prefix.len()..];
                let path: Vec<&str> = rest
                    .split(|c: char| !(c.is_ascii_lowercase() || c == '_' || c == ':'))
                    .next()
                    .unwrap_or_default()
                    .split("::")
                    .filter(|s| !s.is_empty())
                    .collect();
                for n in (1..=path.len()).rev() {
                    let joined = path[..n].join("::");
                    let m = if base.is_empty() {
                        joined
                    } else {
                        format!("{base}::{joined}")
                    };
                    if modules.contains(&m) {
                        if m != me {
                            out.insert(m);
                        }
                        break;
                    }
                }
            }
        }
    }
    out
}

fn find_cycle(
    edges: &BTreeMap<String, BTreeSet<String>>,
    at: &str,
    stack: &mut Vec<String>,
    done: &mut BTreeSet<String>,
) -> Option<Vec<String>> {
    if let Some(i) = stack.iter().position(|m| m == at) {
        let mut cycle = stack[i..].to_vec();
        cycle.push(at.to_string());
        return Some(cycle);
    }
    if !done.insert(at.to_string()) {
        return None;
    }
    stack.push(at.to_string());
    for next in edges.get(at).into_iter().flatten() {
        if let Some(c) = find_cycle(edges, next, stack, done) {
            return Some(c);
        }
    }
    stack.pop();
    None
}

/// Functions longer than the limit: (file, name, lines of code).
fn long_functions(file: &Path, lines: &[String]) -> Vec<(String, String, usize)> {
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let Some(name) = t
            .split("fn ")
            .nth(1)
            .filter(|_| t.starts_with("fn ") || t.contains(" fn "))
            .filter(|_| !t.ends_with(';'))
        else {
            continue;
        };
        let indent = line.len() - t.len();
        let end = lines[i + 1..]
            .iter()
            .position(|l| l.len() > indent && l.starts_with(&format!("{}}}", " ".repeat(indent))))
            .map_or(lines.len(), |k| i + 1 + k);
        let n = lines[i..=end.min(lines.len() - 1)]
            .iter()
            .filter(|l| !l.trim().is_empty())
            .count();
        if n > MAX_FN_LINES {
            let name = name.split(['(', '<']).next().unwrap_or(name).to_string();
            out.push((file.display().to_string(), name, n));
        }
    }
    out
}

#[test]
fn no_import_circles_and_no_overlong_functions() {
    let mut problems = Vec::new();
    for krate in CRATES {
        let src = root().join(krate);
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        let modules: BTreeSet<String> = files.iter().map(|f| module_of(&src, f)).collect();
        let mut edges = BTreeMap::new();
        for f in &files {
            let me = module_of(&src, f);
            let lines = code(f);
            problems.extend(long_functions(f, &lines).into_iter().map(|(f, n, l)| {
                format!("{f}: fn {n} has {l} lines of code (at most {MAX_FN_LINES})")
            }));
            edges.insert(me.clone(), uses(&me, &lines, &modules));
        }
        let mut done = BTreeSet::new();
        for m in &modules {
            if let Some(c) = find_cycle(&edges, m, &mut Vec::new(), &mut done) {
                problems.push(format!("{krate}: import circle {}", c.join(" -> ")));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_world_does_not_depend_on_the_agent() {
    let manifest = std::fs::read_to_string(root().join("world/Cargo.toml")).expect("manifest");
    assert!(
        !manifest.contains("scentswarm-agent"),
        "world/Cargo.toml names the agent crate"
    );
    assert!(manifest.contains("scentswarm-net"));
}

#[test]
fn the_checks_can_fail() {
    let modules: BTreeSet<String> = ["a", "b"].map(String::from).into();
    let mut edges = BTreeMap::new();
    edges.insert(
        "a".to_string(),
        uses("a", &["use crate::b::X;".into()], &modules),
    );
    edges.insert(
        "b".to_string(),
        uses("b", &["crate::a::f();".into()], &modules),
    );
    let cycle = find_cycle(&edges, "a", &mut Vec::new(), &mut BTreeSet::new());
    assert_eq!(cycle.expect("a circle").join(" -> "), "a -> b -> a");
    let long: Vec<String> = std::iter::once("fn long() {".to_string())
        .chain((0..130).map(|k| format!("    let x{k} = {k};")))
        .chain(std::iter::once("}".to_string()))
        .collect();
    assert_eq!(long_functions(Path::new("x.rs"), &long)[0].2, 132);
}
