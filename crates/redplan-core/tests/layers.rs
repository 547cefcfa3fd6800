//! The core's modules form layers that only point down (docs/design.md, "Layers"): a module uses
//! its own top-level module and modules of lower layers, never one of its own layer or above.
//! This test reads every source file's `crate::` paths (test modules aside) and names each use
//! that points up or sideways.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// The layers from the bottom up; the modules of one layer do not use each other.
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["angle", "limits", "progress", "piecewise"],
    &["planar", "spatial"],
    &["scenario"],
    &["collision"],
    &["task"],
    &["prohibited"],
    &["motion"],
    &["planner"],
    &["bound"],
    &["replay"],
    &["map"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|layer| layer.contains(&module))
}

/// The source with comments, string literals and `#[cfg(test)]` items removed, so that only the
/// library's own code is read.
fn library_code(source: &str) -> String {
    let mut out = String::with_capacity(source.len());
    let mut chars = source.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '/' if chars.peek() == Some(&'/') => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            '/' if chars.peek() == Some(&'*') => {
                let mut last = ' ';
                for c in chars.by_ref() {
                    if last == '*' && c == '/' {
                        break;
                    }
                    last = c;
                }
            }
            '\'' if chars.peek() == Some(&'"') => {
                // The character literal '"'.
                chars.next();
                chars.next();
                out.push_str("' '");
            }
            '"' => {
                let mut escaped = false;
                for c in chars.by_ref() {
                    if !escaped && c == '"' {
                        break;
                    }
                    escaped = !escaped && c == '\\';
                }
                out.push_str("\"\"");
            }
            _ => out.push(c),
        }
    }
    strip_test_items(&out)
}

/// Removes every item that follows a `#[cfg(test)]` attribute (up to its closing brace or
/// semicolon).
fn strip_test_items(code: &str) -> String {
    let mut out = String::new();
    let mut rest = code;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let item = &rest[at..];
        let mut depth = 0usize;
        let mut end = item.len();
        for (i, c) in item.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = i + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = i + 1;
                    break;
                }
                _ => {}
            }
        }
        rest = &item[end..];
    }
    out.push_str(rest);
    out
}

/// The top-level modules named by the `crate::` paths of `code`, grouped imports included
/// (`crate::{a, b::c}`).
fn used_modules(code: &str) -> BTreeSet<String> {
    let mut used = BTreeSet::new();
    for (at, _) in code.match_indices("crate::") {
        let before = code[..at].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        let rest = &code[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 1;
            let mut first = true;
            let mut name = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 1 => {
                        first = true;
                        continue;
                    }
                    _ => {}
                }
                if depth == 0 {
                    break;
                }
                if first && depth == 1 {
                    if c.is_alphanumeric() || c == '_' {
                        name.push(c);
                        continue;
                    }
                    if !name.is_empty() {
                        used.insert(std::mem::take(&mut name));
                        first = false;
                    }
                }
            }
            if !name.is_empty() {
                used.insert(name);
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            used.insert(name);
        }
    }
    used
}

/// The top-level module a source file belongs to (`planar/arm.rs` -> `planar`).
fn module_of(relative: &Path) -> String {
    let first = relative
        .components()
        .next()
        .expect("a file")
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// Every use in `code` of a module at or above `module`'s layer, as `module -> used`; an error
/// for a module in no layer.
fn upward_uses(module: &str, code: &str) -> Result<Vec<String>, String> {
    let own = layer_of(module).ok_or_else(|| format!("module `{module}` is in no layer of LAYERS"))?;
    let mut found = Vec::new();
    for used in used_modules(code) {
        if used == module {
            continue;
        }
        // Items of the crate root (the `with_task!` macro, re-exports) belong to no layer.
        let Some(layer) = layer_of(&used) else {
            if used.chars().next().is_some_and(char::is_lowercase) && !is_root_item(&used) {
                found.push(format!("{module} -> {used} (in no layer)"));
            }
            continue;
        };
        if layer >= own {
            found.push(format!("{module} -> {used}"));
        }
    }
    Ok(found)
}

/// Names that the crate root defines or re-exports and that are not modules.
fn is_root_item(name: &str) -> bool {
    matches!(name, "with_task" | "plan" | "certify")
}

fn source_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("an entry").path();
        if path.is_dir() {
            source_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_module_uses_only_the_layers_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    source_files(&src, &mut files);
    files.sort();
    let mut problems = Vec::new();
    for file in &files {
        let relative = file.strip_prefix(&src).expect("under src");
        if relative == Path::new("lib.rs") {
            continue;
        }
        let module = module_of(relative);
        let code = library_code(&fs::read_to_string(file).expect("readable source"));
        match upward_uses(&module, &code) {
            Ok(found) => problems.extend(found.into_iter().map(|p| format!("{}: {p}", relative.display()))),
            Err(e) => problems.push(format!("{}: {e}", relative.display())),
        }
    }
    assert!(files.len() > 20, "read only {} files", files.len());
    assert!(
        problems.is_empty(),
        "uses that point up or sideways:\n{}",
        problems.join("\n")
    );
}

#[test]
fn every_module_of_the_crate_root_is_in_a_layer() {
    let lib = fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).expect("lib.rs");
    for line in library_code(&lib).lines() {
        if let Some(name) = line
            .trim()
            .strip_prefix("pub mod ")
            .or_else(|| line.trim().strip_prefix("mod "))
        {
            let name = name.trim_end_matches(';').trim();
            assert!(
                layer_of(name).is_some(),
                "lib.rs declares `{name}`, which is in no layer"
            );
        }
    }
}

#[test]
fn a_planted_upward_import_is_caught() {
    let planted = "use crate::error::Result;\nuse crate::planner::plan;\n";
    assert_eq!(
        upward_uses("planar", planted).expect("a layered module"),
        vec!["planar -> planner"]
    );
    let sideways = "pub fn f() -> crate::spatial::SpatialArm { todo!() }";
    assert_eq!(
        upward_uses("planar", sideways).expect("a layered module"),
        vec!["planar -> spatial"]
    );
    let grouped = "use crate::{error::Error, motion::{Plan, Sample}};";
    assert_eq!(
        upward_uses("task", grouped).expect("a layered module"),
        vec!["task -> motion"]
    );
}

#[test]
fn test_modules_comments_and_strings_are_not_read() {
    let code = "// crate::planner\nconst A: &str = \"crate::planner\";\n#[cfg(test)]\nmod tests {\n    use crate::planner::plan;\n    fn f() { if true { } }\n}\nuse crate::error::Error;\n";
    assert_eq!(
        used_modules(&library_code(code)),
        BTreeSet::from(["error".to_string()])
    );
}
