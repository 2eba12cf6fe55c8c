//! The modules of the library import each other one way only: reading every `crate::` and
//! `super::` path outside comments and test modules, the graph of modules has no cycle. (A
//! cycle once ran through `error`, `kinematics`, `geometry` and `pose`.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a source file (`kinematics::inverse` for `kinematics/inverse.rs`,
/// `kinematics` for `kinematics/mod.rs`), `None` for `lib.rs`.
fn module_of(root: &Path, file: &Path) -> Option<String> {
    let relative = file.strip_prefix(root).unwrap().with_extension("");
    let mut parts: Vec<String> = relative
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    (parts != ["lib"]).then(|| parts.join("::"))
}

/// The code of a file without comments, doc comments and its test module.
fn code(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or("");
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The identifier-and-`::` paths that follow `prefix` in `text`.
fn paths_after<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    text.match_indices(prefix)
        .map(|(i, _)| {
            let rest = &text[i + prefix.len()..];
            let end = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(rest.len());
            &rest[..end]
        })
        .collect()
}

/// The longest known module that `path` starts with.
fn resolve(
    path: &str,
    modules: &BTreeSet<String>,
    aliases: &BTreeMap<&str, &str>,
) -> Option<String> {
    let parts: Vec<&str> = path.split("::").filter(|p| !p.is_empty()).collect();
    (1..=parts.len()).rev().find_map(|k| {
        let candidate = parts[..k].join("::");
        let candidate = aliases
            .get(candidate.as_str())
            .map_or(candidate.clone(), |a| (*a).to_owned());
        modules.contains(&candidate).then_some(candidate)
    })
}

fn has_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(node) {
            Some(2) => return None,
            Some(1) => {
                let start = stack.iter().position(|n| n == node).unwrap_or(0);
                return Some(stack[start..].to_vec());
            }
            _ => {}
        }
        state.insert(node.to_owned(), 1);
        stack.push(node.to_owned());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(cycle) = visit(next, graph, state, stack) {
                return Some(cycle);
            }
        }
        stack.pop();
        state.insert(node.to_owned(), 2);
        None
    }
    let mut state = BTreeMap::new();
    graph
        .keys()
        .find_map(|node| visit(node, graph, &mut state, &mut Vec::new()))
}

#[test]
fn the_library_modules_import_each_other_one_way() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    let modules: BTreeSet<String> = files.iter().filter_map(|f| module_of(&root, f)).collect();
    assert!(modules.contains("kinematics::inverse") && modules.contains("error"));
    // The short paths that `lib.rs` keeps for modules inside the domains.
    let aliases: BTreeMap<&str, &str> = [
        ("forward_kinematics", "kinematics::forward"),
        ("jacobian", "kinematics::jacobian"),
        ("assembly_modes", "kinematics::assembly_modes"),
        ("singularity", "kinematics::singularity"),
        ("tracking", "kinematics::tracking"),
        ("workspace", "design::workspace"),
        ("arrays", "design::arrays"),
        ("cueing", "drive::cueing"),
        ("motion", "dynamics::motion"),
        ("simulation", "dynamics::simulation"),
        ("Platform", "geometry"),
        ("Pose", "pose"),
        ("JointVector", "pose"),
        ("Error", "error"),
        ("Result", "error"),
        ("Machine", "machine"),
    ]
    .into();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let Some(module) = module_of(&root, file) else {
            continue;
        };
        let text = code(&std::fs::read_to_string(file).unwrap());
        let mut imports = BTreeSet::new();
        for path in paths_after(&text, "crate::") {
            if let Some(m) = resolve(path, &modules, &aliases) {
                imports.insert(m);
            }
        }
        let parent = module.rsplit_once("::").map_or("", |(p, _)| p).to_owned();
        for path in paths_after(&text, "super::") {
            let full = if parent.is_empty() {
                path.to_owned()
            } else {
                format!("{parent}::{path}")
            };
            if let Some(m) = resolve(&full, &modules, &aliases) {
                imports.insert(m);
            }
        }
        imports.remove(&module);
        graph.insert(module, imports);
    }
    assert!(
        graph["geometry"]
            .iter()
            .all(|m| !m.starts_with("kinematics"))
    );
    assert!(!graph["error"].contains("kinematics::inverse"));
    if let Some(cycle) = has_cycle(&graph) {
        panic!(
            "the modules import each other in a circle: {}",
            cycle.join(" -> ")
        );
    }
}

/// The checker finds a cycle when there is one (so its silence above means something).
#[test]
fn a_cycle_is_found() {
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    graph.insert("a".into(), ["b".to_owned()].into());
    graph.insert("b".into(), ["c".to_owned()].into());
    graph.insert("c".into(), ["a".to_owned()].into());
    assert_eq!(has_cycle(&graph).map(|c| c.len()), Some(3));
    graph.insert("c".into(), BTreeSet::new());
    assert_eq!(has_cycle(&graph), None);
}
