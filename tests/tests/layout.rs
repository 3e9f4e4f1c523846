//! The workspace's layout holds: crates depend in one direction (`lfd-core` <- `siamese` <-
//! `tuner`; `sim` on `lfd-core` only; `harness` on all four; `viz` on it, drawing what
//! the libraries computed; `xtask` on `harness` and `viz`), no two
//! sibling modules of a crate use each other, directly or around a cycle, and no module uses its
//! parent's items (the crate root's re-exports aside).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const CRATES: [&str; 7] = [
    "lfd-core", "siamese", "tuner", "sim", "harness", "viz", "xtask",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn crate_dir(name: &str) -> PathBuf {
    match name {
        "xtask" => root().join("xtask"),
        _ => root().join("crates").join(name),
    }
}

/// The workspace crates named in `[dependencies]` of a crate's manifest.
fn dependencies(name: &str) -> BTreeSet<String> {
    let text = std::fs::read_to_string(crate_dir(name).join("Cargo.toml")).unwrap();
    let manifest: toml::Table = toml::from_str(&text).unwrap();
    manifest
        .get("dependencies")
        .and_then(|d| d.as_table())
        .map(|d| {
            d.keys()
                .filter(|k| CRATES.contains(&k.as_str()))
                .cloned()
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn crates_depend_in_the_documented_direction() {
    let allowed: BTreeMap<&str, &[&str]> = BTreeMap::from([
        ("lfd-core", &[][..]),
        ("siamese", &["lfd-core"][..]),
        ("tuner", &["lfd-core", "siamese"][..]),
        ("sim", &["lfd-core"][..]),
        ("harness", &["lfd-core", "siamese", "tuner", "sim"][..]),
        (
            "viz",
            &["lfd-core", "siamese", "tuner", "sim", "harness"][..],
        ),
        (
            "xtask",
            &["lfd-core", "siamese", "tuner", "sim", "harness", "viz"][..],
        ),
    ]);
    for (name, allowed) in &allowed {
        let deps = dependencies(name);
        let extra: Vec<_> = deps
            .iter()
            .filter(|d| !allowed.contains(&d.as_str()))
            .collect();
        assert!(
            extra.is_empty(),
            "{name} depends on {extra:?} against the direction"
        );
    }
    assert!(dependencies("xtask").contains("harness"));
    assert!(dependencies("xtask").contains("viz"));
    assert!(dependencies("harness").contains("sim"));
}

/// Every module of a crate (path from the crate root) and its file.
fn modules(src: &Path) -> BTreeMap<Vec<String>, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let relative = path.strip_prefix(src).unwrap().with_extension("");
            let mut parts: Vec<String> = relative
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if matches!(
                parts.last().map(String::as_str),
                Some("mod" | "lib" | "main")
            ) {
                parts.pop();
            }
            out.insert(parts, path);
        }
    }
    out
}

/// The paths a file names through `crate::` and `super::` (tests at the file's end excluded),
/// resolved from the crate root; a grouped import (`crate::{a, b::c}`) names each of its paths.
fn references(module: &[String], text: &str) -> Vec<Vec<String>> {
    let code: String = text
        .split("#[cfg(test)]")
        .next()
        .unwrap_or("")
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = Vec::new();
    for (prefix, base) in [
        ("crate::", Vec::new()),
        ("super::", module[..module.len().saturating_sub(1)].to_vec()),
    ] {
        let mut rest = code.as_str();
        while let Some(i) = rest.find(prefix) {
            let before = rest[..i].chars().last();
            rest = &rest[i + prefix.len()..];
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            use_tree(rest, base.clone(), &mut out);
        }
    }
    out
}

/// The paths of the path or use tree at the start of `text`, each after `base`; returns what
/// follows the tree.
fn use_tree<'a>(text: &'a str, mut path: Vec<String>, out: &mut Vec<Vec<String>>) -> &'a str {
    let mut tail = text.trim_start();
    loop {
        if let Some(group) = tail.strip_prefix('{') {
            tail = group;
            loop {
                tail = tail.trim_start();
                if let Some(t) = tail.strip_prefix('}') {
                    return t;
                }
                if tail.is_empty() {
                    return tail;
                }
                tail = use_tree(tail, path.clone(), out).trim_start();
                tail = tail.strip_prefix(',').unwrap_or(tail);
            }
        }
        let end = tail
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(tail.len());
        if end == 0 {
            break;
        }
        path.push(tail[..end].to_string());
        tail = &tail[end..];
        match tail.strip_prefix("::") {
            Some(t) => tail = t,
            None => break,
        }
    }
    // `self` in a group names the module itself
    if path.last().is_some_and(|p| p == "self") {
        path.pop();
    }
    out.push(path);
    // skip an `as` rename so the group's next entry is found
    let trimmed = tail.trim_start();
    if let Some(renamed) = trimmed.strip_prefix("as ") {
        let renamed = renamed.trim_start();
        let end = renamed
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(renamed.len());
        return &renamed[end..];
    }
    tail
}

/// The items a file defines at its top level (not those it re-exports with `use`).
fn defined_items(text: &str) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut out = BTreeSet::new();
    for line in code.lines() {
        // top level only: no indentation
        if line.starts_with([' ', '\t']) {
            continue;
        }
        let mut words = line
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .filter(|w| !w.is_empty());
        let mut previous = "";
        for word in words.by_ref() {
            if matches!(
                previous,
                "struct" | "enum" | "fn" | "type" | "trait" | "const" | "static" | "union"
            ) {
                out.insert(word.to_string());
                break;
            }
            if !matches!(
                word,
                "pub"
                    | "crate"
                    | "struct"
                    | "enum"
                    | "fn"
                    | "type"
                    | "trait"
                    | "const"
                    | "static"
                    | "union"
                    | "unsafe"
                    | "async"
                    | "extern"
            ) {
                break;
            }
            previous = word;
        }
    }
    out
}

/// `(user, used)` pairs of sibling modules, keyed by their parent's path.
type SiblingEdges = BTreeMap<Vec<String>, BTreeSet<(String, String)>>;

/// Edges between sibling modules, keyed by the parent: `a` uses `b` when an item of `a` (or
/// below it) names an item of `b` (or below it).
fn sibling_edges(src: &Path) -> (SiblingEdges, Vec<String>) {
    let modules = modules(src);
    let root_text = modules
        .get(&Vec::new())
        .map(|file| std::fs::read_to_string(file).unwrap())
        .unwrap_or_default();
    let root_items = defined_items(&root_text);
    // the root's children it names (`child::item`, as `pub use child::…` does)
    let root_uses: BTreeSet<String> = modules
        .keys()
        .filter(|m| m.len() == 1)
        .map(|m| m[0].clone())
        .filter(|child| {
            let needle = format!("{child}::");
            root_text.match_indices(&needle).any(|(i, _)| {
                !root_text[..i]
                    .chars()
                    .last()
                    .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':')
            })
        })
        .collect();
    let mut edges = SiblingEdges::new();
    let mut parent_uses = Vec::new();
    for (module, file) in &modules {
        let text = std::fs::read_to_string(file).unwrap();
        for reference in references(module, &text) {
            // the longest prefix of the reference that is a module
            let target = (0..=reference.len())
                .rev()
                .map(|n| reference[..n].to_vec())
                .find(|p| modules.contains_key(p))
                .unwrap_or_default();
            let common = module
                .iter()
                .zip(&target)
                .take_while(|(a, b)| a == b)
                .count();
            if common == target.len() {
                // an item of the module itself or of an ancestor; the crate root's re-exports
                // (`crate::Result`) are aliases of its children's items, but an item the root
                // defines itself makes the root and the child use each other
                if !target.is_empty() && common < module.len() {
                    parent_uses.push(format!(
                        "{} uses an item of its parent module {}",
                        module.join("::"),
                        target.join("::")
                    ));
                } else if target.is_empty()
                    && !module.is_empty()
                    && let Some(item) = reference.first()
                    && root_items.contains(item)
                    && root_uses.contains(&module[0])
                {
                    parent_uses.push(format!(
                        "{} uses `{item}`, which the crate root defines itself, and the root \
                         uses it: move `{item}` into a module of its own",
                        module.join("::")
                    ));
                }
                continue;
            }
            if common == module.len() {
                continue; // a module naming its own children
            }
            edges
                .entry(module[..common].to_vec())
                .or_default()
                .insert((module[common].clone(), target[common].clone()));
        }
    }
    (edges, parent_uses)
}

/// A cycle among `edges`, if there is one.
fn cycle(edges: &BTreeSet<(String, String)>) -> Option<Vec<String>> {
    let nodes: BTreeSet<&String> = edges.iter().flat_map(|(a, b)| [a, b]).collect();
    fn visit<'a>(
        node: &'a String,
        edges: &'a BTreeSet<(String, String)>,
        path: &mut Vec<&'a String>,
        done: &mut BTreeSet<&'a String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|n| *n == node) {
            let mut c: Vec<String> = path[i..].iter().map(|s| s.to_string()).collect();
            c.push(node.clone());
            return Some(c);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node);
        for (_, next) in edges.iter().filter(|(a, _)| a == node) {
            if let Some(c) = visit(next, edges, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(node);
        None
    }
    let mut done = BTreeSet::new();
    nodes
        .into_iter()
        .find_map(|n| visit(n, edges, &mut Vec::new(), &mut done))
}

#[test]
fn no_module_cycle_within_a_crate() {
    let mut problems = Vec::new();
    for name in CRATES {
        let (edges, parent_uses) = sibling_edges(&crate_dir(name).join("src"));
        problems.extend(parent_uses.into_iter().map(|p| format!("{name}: {p}")));
        for (parent, edges) in &edges {
            if let Some(c) = cycle(edges) {
                problems.push(format!(
                    "{name}: modules of `{}` use each other: {}",
                    if parent.is_empty() {
                        "crate".to_string()
                    } else {
                        parent.join("::")
                    },
                    c.join(" -> ")
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_cycle_finder_finds_a_cycle() {
    let edges: BTreeSet<(String, String)> = [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    assert!(cycle(&edges).is_some());
    let acyclic: BTreeSet<(String, String)> = [("a", "b"), ("b", "c"), ("a", "c")]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    assert_eq!(cycle(&acyclic), None);
}

#[test]
fn a_child_using_what_its_root_defines_is_refused_and_groups_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::write(
        src.join("lib.rs"),
        "mod child;\nmod other;\npub use child::Made;\n\npub struct Root;\n",
    )
    .unwrap();
    std::fs::write(
        src.join("child.rs"),
        "use crate::{\n    Root,\n    other::{Helper as H, self},\n};\npub struct Made;\n",
    )
    .unwrap();
    std::fs::write(src.join("other.rs"), "pub struct Helper;\n").unwrap();
    let (edges, parent_uses) = sibling_edges(src);
    assert_eq!(parent_uses.len(), 1, "{parent_uses:?}");
    assert!(parent_uses[0].contains("`Root`"), "{parent_uses:?}");
    assert!(edges[&Vec::new()].contains(&("child".to_string(), "other".to_string())));
}
