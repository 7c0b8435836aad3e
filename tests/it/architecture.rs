//! The library's rooms import one way only: each top-level module of
//! `src/` (a file or a folder) may use only modules on lower floors, so the
//! module graph has no cycle. The floors are those of docs/architecture.md;
//! a new module must be given one here and there.

use std::collections::BTreeMap;
use std::path::Path;

/// Floors from the ground up; a module may import only from lower floors.
const FLOORS: &[&[&str]] = &[
    &["ids", "rng", "distance", "error", "names", "simd", "threads"],
    &["input", "memory"],
    &["path", "atomic_file", "world"],
    &["table"],
    &["baseline", "exploit"],
    &["learn", "eval"],
    &["persist", "render"],
    &["export", "train", "compress"],
];

/// Not rooms of the library: the binary's command line and the crate root.
const OUTSIDE: &[&str] = &["cli", "main", "lib"];

fn floor_of(module: &str) -> Option<usize> {
    FLOORS.iter().position(|f| f.contains(&module))
}

/// `text` without its `#[cfg(test)]` items (a `use` line, or a module up
/// to its matching brace).
fn without_tests(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        let item_end = match (rest.find('{'), rest.find(';')) {
            (Some(brace), semi) if semi.is_none_or(|s| brace < s) => {
                let mut depth = 0;
                let mut end = rest.len();
                for (j, c) in rest[brace..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = brace + j + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            (_, Some(semi)) => semi + 1,
            _ => rest.len(),
        };
        rest = &rest[item_end..];
    }
    out.push_str(rest);
    out
}

/// The top-level modules that `text` names as `crate::NAME` (or
/// `$crate::NAME` in macros), outside comments and test items.
fn imports(text: &str) -> Vec<String> {
    let code = without_tests(text);
    let mut found = Vec::new();
    for line in code.lines() {
        let line = line.trim_start();
        if line.starts_with("//") {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            if let Some(group) = rest.strip_prefix('{') {
                // `use crate::{a, b::c}`: every first segment in the group.
                let group = group.split('}').next().unwrap_or("");
                for item in group.split(',') {
                    let name = item.trim().split("::").next().unwrap_or("").trim();
                    if !name.is_empty() {
                        found.push(name.to_string());
                    }
                }
                continue;
            }
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            found.push(name);
        }
    }
    found
}

fn walk(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            walk(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs")
            && path.file_name().is_some_and(|n| n != "tests.rs")
        {
            // (A `tests.rs` is a `#[cfg(test)] mod tests;` of its folder:
            // test code, which may use any module, as test modules may.)
            out.push(path);
        }
    }
}

#[test]
fn modules_import_only_from_lower_floors() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    walk(&src, &mut files);
    // Items the crate root re-exports, named by where they live.
    let root_items: BTreeMap<&str, &str> = [
        ("SeededRng", "rng"),
        ("Table", "table"),
        ("Distance", "distance"),
        ("DistanceKind", "distance"),
        ("Error", "error"),
        ("Result", "error"),
        ("Model", "world"),
        ("World", "world"),
        ("with_table", "table"),
        ("with_distance", "distance"),
        ("with_any", "distance"),
        ("by_distance_enum", "distance"),
    ]
    .into_iter()
    .collect();
    let mut wrong = Vec::new();
    let mut unplaced = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).unwrap();
        let top = rel
            .iter()
            .next()
            .unwrap()
            .to_str()
            .unwrap()
            .trim_end_matches(".rs");
        if OUTSIDE.contains(&top) {
            continue;
        }
        let Some(floor) = floor_of(top) else {
            unplaced.push(top.to_string());
            continue;
        };
        for name in imports(&std::fs::read_to_string(file).unwrap()) {
            let target = root_items.get(name.as_str()).copied().unwrap_or(name.as_str());
            if target == top || target == "self" || target == "super" {
                continue;
            }
            match floor_of(target) {
                Some(f) if f < floor => {}
                Some(f) => wrong.push(format!(
                    "{} (floor {floor}) imports {target} (floor {f})",
                    rel.display()
                )),
                None => unplaced.push(format!("{target} (named in {})", rel.display())),
            }
        }
    }
    unplaced.sort();
    unplaced.dedup();
    assert!(
        unplaced.is_empty(),
        "modules with no floor in tests/it/architecture.rs and docs/architecture.md: {unplaced:?}"
    );
    assert!(
        wrong.is_empty(),
        "imports that run up or sideways:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_import_reader_sees_groups_paths_and_macros() {
    let text = "use crate::{table::Row, world};\nlet x = crate::learn::Rule::Paper;\n// crate::train in a comment\n$crate::simd::avx2_in_use()\n#[cfg(test)]\nuse crate::cli;\n#[cfg(test)]\nmod tests {\n    use crate::train;\n    fn f() { crate::cli::x(); }\n}\nuse crate::eval;";
    assert_eq!(imports(text), ["table", "world", "learn", "simd", "eval"]);
}
