//! The shape of the code, checked: no import circles between the files of a
//! crate, no function longer than 120 lines of code outside tests, and the
//! world independent of the agent crate (both open their sessions through
//! `scentswarm-net`). Clippy's `too_many_lines` misses functions whose body is
//! an `async` block, so the length is counted here too.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library and binary sources of the workspace's crates, by crate.
const CRATES: [&str; 8] = [
    "common/model/src",
    "common/protocol/src",
    "common/net/src",
    "world/records/src",
    "world/src",
    "world/python/src",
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

/// The library, binary and bench sources of every crate (not its tests), with
/// their text before `#[cfg(test)]` and without comment lines.
fn non_test_sources() -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    for krate in CRATES {
        rust_files(&root().join(krate), &mut files);
    }
    files
        .into_iter()
        .map(|f| {
            let text = code(&f).join("\n");
            (f, text)
        })
        .collect()
}

/// The files among `sources` (outside `owners`) whose code holds the string
/// literal `literal`, quotes included.
fn holders(sources: &[(PathBuf, String)], literal: &str, owners: &[&str]) -> Vec<String> {
    let quoted = format!("\"{literal}\"");
    sources
        .iter()
        .filter(|(f, text)| {
            let rel = f.strip_prefix(root()).unwrap_or(f).to_string_lossy();
            text.contains(&quoted) && !owners.iter().any(|o| rel.ends_with(o))
        })
        .map(|(f, _)| f.display().to_string())
        .collect()
}

#[test]
fn only_the_run_directory_module_names_its_files() {
    use scentswarm_records::rundir;
    let sources = non_test_sources();
    let names = [
        rundir::SCENARIO,
        rundir::TRAJECTORY,
        rundir::EVENTS,
        rundir::METRICS,
        rundir::TIMING,
        rundir::MCAP,
        rundir::CHECKPOINT,
        rundir::LOGS,
        rundir::WORLD_LOG,
        rundir::SUPERVISOR_LOG,
        rundir::SECURE,
        rundir::AVR,
        "paths.svg",
        "paths.png",
    ];
    let mut problems = Vec::new();
    for name in names {
        // The bench's `docker-compose logs` is Compose's subcommand, not the
        // run directory's logs/.
        let owners: &[&str] = if name == rundir::LOGS {
            &["world/records/src/rundir.rs", "deploy/src/bench/hosts.rs"]
        } else {
            &["world/records/src/rundir.rs"]
        };
        for f in holders(&sources, name, owners) {
            problems.push(format!("{f} spells the run directory's {name}"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    // The check can fail: a file that spells a name is found.
    let planted = vec![(
        root().join("x.rs"),
        "dir.join(\"events.jsonl\")".to_string(),
    )];
    assert_eq!(holders(&planted, rundir::EVENTS, &[]).len(), 1);
}

#[test]
fn the_world_s_and_the_agent_s_flags_are_spelled_in_one_place_each() {
    use clap::CommandFactory;
    let sources = non_test_sources();
    let flags = |c: clap::Command| -> Vec<String> {
        c.get_arguments()
            .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
            .filter(|l| l != "--help" && l != "--version")
            .collect()
    };
    let programs = [
        (
            "world",
            flags(scentswarm_world::cli::WorldCommand::command()),
            vec!["world/src/cli.rs", "world/src/scenario_args.rs"],
        ),
        (
            "agent",
            flags(scentswarm_agent::cli::BuiltInCommand::command()),
            vec!["agent/src/cli.rs"],
        ),
    ];
    // A flag both programs take may be spelled by each program's owner, and
    // the other typed command lines (the bench agent's, the viewer's) spell
    // their own flags of the same names; `--ros2` and `--ros2-domain` are
    // one typed struct that every program taking them flattens.
    let mut owners: Vec<&str> = programs.iter().flat_map(|p| p.2.clone()).collect();
    owners.extend([
        "deploy/src/bench/agent.rs",
        "deploy/src/live/view/mod.rs",
        "common/protocol/src/ros2/mod.rs",
        // `up`'s own flags (`--run`, `--out`, `--clock` …, named as the
        // world's), and the command line `bench scale` starts it with.
        "deploy/src/launch/up.rs",
    ]);
    let mut problems = Vec::new();
    for (program, flags, _) in &programs {
        assert!(flags.len() > 4, "{program} has flags: {flags:?}");
        for flag in flags {
            for f in holders(&sources, flag, &owners) {
                problems.push(format!("{f} spells {program}'s {flag}"));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// What the world's crate makes `pub` that no other crate names: each item
/// a line `file: name` (crude, by name: a word used elsewhere counts as used).
fn unused_pub_items(crate_dir: &str) -> Vec<String> {
    let mut mine = Vec::new();
    rust_files(&root().join(crate_dir), &mut mine);
    let mut elsewhere = Vec::new();
    for dir in ["common", "world", "agent", "deploy", "tests"] {
        rust_files(&root().join(dir), &mut elsewhere);
    }
    let others: String = elsewhere
        .iter()
        .filter(|f| !mine.contains(f) || f.ends_with("main.rs"))
        .filter_map(|f| std::fs::read_to_string(f).ok())
        .collect::<Vec<_>>()
        .join("\n");
    let words: BTreeSet<&str> = others
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .collect();
    let mut unused = Vec::new();
    for f in mine.iter().filter(|f| !f.ends_with("main.rs")) {
        for line in code(f) {
            let t = line.trim_start();
            let Some(rest) = t.strip_prefix("pub ") else {
                continue;
            };
            let rest = ["async ", "const ", "unsafe "]
                .iter()
                .fold(rest, |r, q| r.strip_prefix(q).unwrap_or(r));
            let Some((kind, tail)) = rest.split_once(' ') else {
                continue;
            };
            if !["fn", "struct", "enum", "trait", "const", "type", "static"].contains(&kind) {
                continue;
            }
            let name: String = tail
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !words.contains(name.as_str()) {
                unused.push(format!("{}: {name}", f.display()));
            }
        }
    }
    unused
}

#[test]
fn the_world_makes_public_only_what_other_crates_use() {
    // Public as parts of what other crates use, without being named there:
    // tests/checkpoint.rs steps a Stepper through InProcess, a Boundary, whose
    // hooks take Arrivals; CommandIntake (used by the tests) shows its
    // IntakeRecord; ScenarioArgs (used by the command line) holds a NoiseArg.
    let through_others = ["Boundary", "Arrival", "IntakeRecord", "NoiseArg"];
    let unused: Vec<String> = unused_pub_items("world/src")
        .into_iter()
        .filter(|l| {
            !through_others
                .iter()
                .any(|n| l.ends_with(&format!(": {n}")))
        })
        .collect();
    assert!(
        unused.is_empty(),
        "pub in world but named by no other crate (make them pub(crate)):\n{}",
        unused.join("\n")
    );
}
