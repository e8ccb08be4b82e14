//! The library's layers flow one way: no two top-level modules of `src/` reach each other
//! through `crate::` paths (test code excluded), and the library never knows about the CLI.
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The binary's own files (`src/main.rs`, `src/bin/`) are not library modules.
fn top_level_modules(src: &Path) -> BTreeSet<String> {
    std::fs::read_dir(src)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .map(|n| n.strip_suffix(".rs").map(str::to_string).unwrap_or(n))
        .filter(|n| !matches!(n.as_str(), "lib" | "main" | "bin"))
        .collect()
}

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

/// Identifiers that follow `crate::`, and the names inside `use crate::{a, b::c}` groups.
fn crate_paths(text: &str) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut names = BTreeSet::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            for item in inner.split(',') {
                names.insert(ident(item.trim()));
            }
        } else {
            names.insert(ident(rest));
        }
    }
    names
}

fn dependency_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mods = top_level_modules(src);
    let mut graph: BTreeMap<String, BTreeSet<String>> = mods.iter().map(|m| (m.clone(), BTreeSet::new())).collect();
    let mut files = Vec::new();
    rust_files(src, &mut files);
    for f in files {
        let rel = f.strip_prefix(src).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_string_lossy();
        let top = first.strip_suffix(".rs").unwrap_or(&first).to_string();
        let name = f.file_name().unwrap().to_string_lossy();
        if !mods.contains(&top) || name == "tests.rs" || name == "test_problems.rs" {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code = &text[..text.find("#[cfg(test)]").unwrap_or(text.len())];
        let deps = graph.get_mut(&top).unwrap();
        deps.extend(crate_paths(code).into_iter().filter(|d| mods.contains(d) && *d != top));
    }
    graph
}

fn reaches(graph: &BTreeMap<String, BTreeSet<String>>, from: &str, to: &str) -> bool {
    let mut seen = BTreeSet::new();
    let mut stack = vec![from.to_string()];
    while let Some(m) = stack.pop() {
        if m == to {
            return true;
        }
        if seen.insert(m.clone()) {
            stack.extend(graph[&m].iter().cloned());
        }
    }
    false
}

fn cycles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<(String, String)> {
    let mut out = BTreeSet::new();
    for (a, deps) in graph {
        for b in deps {
            if reaches(graph, b, a) {
                out.insert((a.min(b).clone(), a.max(b).clone()));
            }
        }
    }
    out.into_iter().collect()
}

#[test]
fn no_cycles_between_top_level_modules() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let graph = dependency_graph(&src);
    assert!(
        graph.len() >= 10,
        "found only {} modules in {}",
        graph.len(),
        src.display()
    );
    let found = cycles(&graph);
    assert!(found.is_empty(), "import cycles between top-level modules: {found:?}");
}

#[test]
fn the_checker_finds_a_cycle() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, b) in [
        ("spec", "model"),
        ("model", "lmi"),
        ("lmi", "spec"),
        ("verify", "model"),
    ] {
        g.entry(a.into()).or_default().insert(b.into());
        g.entry(b.into()).or_default();
    }
    let found = cycles(&g);
    assert_eq!(found.len(), 3, "{found:?}");
    assert!(!found.iter().any(|(a, b)| a == "verify" || b == "verify"));
    assert_eq!(
        crate_paths("use crate::{spec::Spec, model};\nlet x = crate::lmi::f();"),
        ["lmi", "model", "spec"].map(String::from).into()
    );
}
#[test]
fn the_library_never_names_the_cli() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        if rel.starts_with("main.rs") || rel.starts_with("bin") {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for banned in ["clap::", "indicatif", "ExitCode", "crate::cli"] {
            assert!(
                !text.contains(banned),
                "{} uses {banned}: the CLI belongs in the binary",
                rel.display()
            );
        }
    }
}

/// `(file, function, lines)` of every function in `src/` longer than `limit` lines with no
/// `// Length:` reason in the lines just above it.
fn long_functions_without_a_reason(src: &Path, limit: usize) -> Vec<(String, String, usize)> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut out = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let trimmed = line.trim_start();
            let indent = line.len() - trimmed.len();
            let decl = [
                "fn ",
                "pub fn ",
                "pub(crate) fn ",
                "pub(super) fn ",
                "pub unsafe extern \"C\" fn ",
                "unsafe fn ",
            ]
            .iter()
            .find_map(|p| trimmed.strip_prefix(p));
            let Some(rest) = decl else { continue };
            if line.trim_end().ends_with(';') {
                continue;
            }
            let close = lines[i + 1..]
                .iter()
                .position(|l| l.len() > indent && l[..indent].trim().is_empty() && l[indent..].starts_with('}'))
                .map_or(lines.len(), |p| i + 1 + p);
            let len = close - i + 1;
            let reason = lines[i.saturating_sub(6)..i].iter().any(|l| l.contains("// Length:"));
            if len > limit && !reason {
                let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                out.push((f.display().to_string(), name, len));
            }
        }
    }
    out
}

#[test]
fn functions_over_100_lines_say_why() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let found = long_functions_without_a_reason(&src, 100);
    assert!(
        found.is_empty(),
        "split these or write `// Length: <why>` above them: {found:?}"
    );
    // The checker itself: every function counts at a limit of 1 line.
    assert!(!long_functions_without_a_reason(&src, 1).is_empty());
}
