//! The crate's layers, checked from its source text: `model` imports neither `api` nor
//! `service`, `api` never imports `service`, and within `api` every module imports only modules
//! below it in [`API_LAYERS`]. A strict order has no cycle, so an import that points up or
//! closes a cycle fails here, naming the file, the module it reaches and both layers.
//!
//! Only what is compiled into the library counts: comments and `#[cfg(test)] mod tests` blocks
//! are left out (a unit test may drive an operation from a module below it).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

/// The modules of `src/api`, lowest first: a module may import those before it.
///
/// - errors and the request's context (files, error, fleet, limits),
/// - the field rules and the request bodies (rules, request),
/// - the model set-up, the answers, the cost budget and the drawings (resolve, response,
///   budget, render),
/// - what an operation is, the operations and the sites built on them (operation, ops,
///   decision, sites),
/// - the list of the operations (catalog).
const API_LAYERS: &[&str] = &[
    "files",
    "error",
    "fleet",
    "limits",
    "rules",
    "request",
    "resolve",
    "response",
    "budget",
    "render",
    "operation",
    "ops",
    "decision",
    "sites",
    "catalog",
];

/// An import that breaks the layering.
#[derive(Debug, PartialEq)]
struct Violation {
    file: String,
    reaches: String,
    why: String,
}

/// The source text without comments and without `#[cfg(test)] mod … { … }` blocks.
fn compiled_text(source: &str) -> String {
    let mut kept = String::new();
    for line in source.lines() {
        let code = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        kept.push_str(code);
        kept.push('\n');
    }
    let mut out = String::new();
    let mut rest = kept.as_str();
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let after = &rest[at + "#[cfg(test)]".len()..];
        if after.trim_start().starts_with("mod ") && after.find('{').is_some_and(|b| !after[..b].contains(';')) {
            let open = after.find('{').unwrap_or(0);
            let mut depth = 0usize;
            let mut end = after.len();
            for (i, c) in after[open..].char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            end = open + i + 1;
                            break;
                        }
                    }
                    _ => {}
                }
            }
            rest = &after[end..];
        } else {
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

/// The identifier at the start of `s`.
fn ident(s: &str) -> &str {
    let end = s.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(s.len());
    &s[..end]
}

/// The first path segment of each item of the `{ … }` group at the start of `s`.
fn group_heads(s: &str) -> Vec<String> {
    let mut heads = Vec::new();
    let mut depth = 0usize;
    let mut at_item = true;
    for (i, c) in s.char_indices() {
        match c {
            '{' => {
                depth += 1;
                if depth == 1 {
                    at_item = true;
                    continue;
                }
            }
            '}' => {
                depth -= 1;
                if depth == 0 {
                    break;
                }
            }
            ',' if depth == 1 => {
                at_item = true;
                continue;
            }
            _ => {}
        }
        if depth == 1 && at_item && !c.is_whitespace() {
            heads.push(ident(&s[i..]).to_string());
            at_item = false;
        }
    }
    heads
}

/// Every path in `text` that starts at `crate::`, `super::` or `self::`, as an absolute module
/// path (`["api", "error", "ApiError"]`: the first segments are enough), for a file whose module
/// is `module` (its directory's module for a `mod.rs`).
fn reached_paths(text: &str, module: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes = text.as_bytes();
    for start in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(found) = text[from..].find(start) {
            let at = from + found;
            from = at + start.len();
            // A whole path only: not the tail of `foo_super::`, not the middle of `super::super::`.
            if at > 0 && (bytes[at - 1].is_ascii_alphanumeric() || bytes[at - 1] == b'_' || bytes[at - 1] == b':') {
                continue;
            }
            let mut path: Vec<String> = match start {
                "crate::" => Vec::new(),
                _ => module.to_vec(),
            };
            let mut rest = &text[at..];
            loop {
                if let Some(r) = rest.strip_prefix("crate::") {
                    rest = r;
                } else if let Some(r) = rest.strip_prefix("super::") {
                    path.pop();
                    rest = r;
                } else if let Some(r) = rest.strip_prefix("self::") {
                    rest = r;
                } else {
                    break;
                }
            }
            if rest.starts_with('{') {
                for head in group_heads(rest) {
                    let mut p = path.clone();
                    p.push(head);
                    out.push(p);
                }
                continue;
            }
            let mut p = path;
            while !rest.is_empty() {
                let segment = ident(rest);
                if segment.is_empty() {
                    break;
                }
                p.push(segment.to_string());
                rest = &rest[segment.len()..];
                match rest.strip_prefix("::") {
                    Some(r) if !r.starts_with('{') => rest = r,
                    Some(r) => {
                        for head in group_heads(r) {
                            let mut q = p.clone();
                            q.push(head);
                            out.push(q);
                        }
                        p.clear();
                        break;
                    }
                    None => break,
                }
            }
            if !p.is_empty() {
                out.push(p);
            }
        }
    }
    out
}

/// The module of `api` an item re-exported at the root of `api` comes from, by name.
fn root_reexports(api_mod_rs: &str) -> BTreeMap<String, String> {
    let mut names = BTreeMap::new();
    for line in compiled_text(api_mod_rs).lines() {
        let Some(rest) = line.trim().strip_prefix("pub use ") else {
            continue;
        };
        let module = ident(rest).to_string();
        let items = &rest[module.len()..];
        if let Some(group) = items.strip_prefix("::").filter(|g| g.starts_with('{')) {
            for head in group_heads(group) {
                names.insert(head, module.clone());
            }
        } else if let Some(item) = items.strip_prefix("::") {
            names.insert(ident(item).to_string(), module);
        }
    }
    names
}

/// The module path of a file under `src/` (`src/api/sites/mod.rs` is `["api", "sites"]`).
fn module_of(relative: &Path) -> Vec<String> {
    let mut parts: Vec<String> = relative
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib" || p == "main") {
        parts.pop();
    }
    parts
}

/// The violations of one file, its module path `module` and its compiled text `text`.
fn check_file(file: &str, module: &[String], text: &str, reexports: &BTreeMap<String, String>) -> Vec<Violation> {
    let mut found = Vec::new();
    let top = module.first().map(String::as_str).unwrap_or("");
    for path in reached_paths(text, module) {
        let target = path.first().map(String::as_str).unwrap_or("");
        let mut violation = |reaches: String, why: String| {
            let v = Violation {
                file: file.to_string(),
                reaches,
                why,
            };
            if !found.contains(&v) {
                found.push(v);
            }
        };
        match (top, target) {
            ("model", "api" | "service") => {
                violation(target.into(), "the model imports neither api nor service".into())
            }
            ("api", "service") => violation(target.into(), "api never imports service".into()),
            ("api", "api") if module.len() >= 2 => {
                let Some(head) = path.get(1) else { continue };
                let reached = reexports.get(head).cloned().unwrap_or_else(|| head.clone());
                let here = &module[1];
                if reached == *here {
                    continue;
                }
                let (Some(from), Some(to)) = (
                    API_LAYERS.iter().position(|m| m == here),
                    API_LAYERS.iter().position(|m| *m == reached),
                ) else {
                    violation(
                        format!("api::{reached}"),
                        format!("`api::{here}` or `api::{reached}` is not in API_LAYERS: give it its layer"),
                    );
                    continue;
                };
                if to > from {
                    violation(
                        format!("api::{reached}"),
                        format!(
                            "`api::{here}` (layer {from}) may import only modules below it; `api::{reached}` is layer {to}"
                        ),
                    );
                }
            }
            _ => {}
        }
    }
    found
}

fn rust_files(dir: &Path, into: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("a source directory") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, into);
        } else if path.extension().is_some_and(|e| e == "rs") {
            into.push(path);
        }
    }
}

/// The violations of the crate's source under `src`.
fn check_crate(src: &Path) -> Vec<Violation> {
    let reexports = root_reexports(&fs::read_to_string(src.join("api/mod.rs")).expect("src/api/mod.rs"));
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files.sort();
    let mut found = Vec::new();
    for path in files {
        let relative = path.strip_prefix(src).expect("under src");
        let module = module_of(relative);
        let text = compiled_text(&fs::read_to_string(&path).expect("a source file"));
        found.extend(check_file(&relative.display().to_string(), &module, &text, &reexports));
    }
    found
}

fn api(module: &[&str]) -> Vec<String> {
    module.iter().map(|m| m.to_string()).collect()
}

#[test]
fn every_import_points_down() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let found = check_crate(&src);
    assert!(
        found.is_empty(),
        "imports that break the layering:\n{}",
        found
            .iter()
            .map(|v| format!("  {} reaches {}: {}", v.file, v.reaches, v.why))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn every_api_module_has_a_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/api");
    let mut modules: Vec<String> = fs::read_dir(&src)
        .expect("src/api")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.is_dir() || p.file_name().is_some_and(|n| n != "mod.rs"))
        .map(|p| p.file_stem().expect("a name").to_string_lossy().into_owned())
        .collect();
    modules.sort();
    let mut layered: Vec<String> = API_LAYERS.iter().map(|m| m.to_string()).collect();
    layered.sort();
    assert_eq!(modules, layered);
}

#[test]
fn an_upward_import_is_found() {
    let none = BTreeMap::new();
    // `rules` (layer 4) reaching `sites` (layer 13), in each way a path can be written.
    for text in [
        "use crate::api::sites::STATE_PREFIX;",
        "use crate::api::{error::FieldError, sites};",
        "let p = super::sites::STATE_PREFIX;",
        "use super::{sites::Site, error};",
    ] {
        let found = check_file("api/rules/mod.rs", &api(&["api", "rules"]), text, &none);
        assert_eq!(found.len(), 1, "{text}: {found:?}");
        assert_eq!(found[0].reaches, "api::sites", "{text}");
    }
    // From a file below `rules`, `super::super::` climbs to `api`.
    let found = check_file(
        "api/rules/fields.rs",
        &api(&["api", "rules", "fields"]),
        "use super::super::catalog::all;",
        &none,
    );
    assert_eq!(found.len(), 1, "{found:?}");
    // An item re-exported at the root is charged to the module it comes from.
    let reexports = root_reexports("pub use limits::{Context, Limits};\npub use error::ApiError;");
    let found = check_file(
        "api/error.rs",
        &api(&["api", "error"]),
        "use crate::api::Context;",
        &reexports,
    );
    assert_eq!(found[0].reaches, "api::limits");
}

#[test]
fn imports_that_point_down_pass() {
    let none = BTreeMap::new();
    for text in [
        "use crate::api::error::FieldError;",
        "use super::{error::ApiError, limits::Limits};",
        "use super::*;",
        "use self::inner::Thing;",
        "use crate::model::road::RoadClass;",
        "// use crate::api::catalog; (a comment)",
    ] {
        let text = compiled_text(text);
        let found = check_file("api/rules/mod.rs", &api(&["api", "rules"]), &text, &none);
        assert!(found.is_empty(), "{text}: {found:?}");
    }
}

#[test]
fn the_model_and_api_do_not_reach_up() {
    let none = BTreeMap::new();
    let found = check_file(
        "model/road.rs",
        &api(&["model", "road"]),
        "use crate::api::error::FieldError;",
        &none,
    );
    assert_eq!(found.len(), 1);
    let found = check_file(
        "api/error.rs",
        &api(&["api", "error"]),
        "fn f() { crate::service::metrics::count(); }",
        &none,
    );
    assert_eq!(found.len(), 1);
}

#[test]
fn a_unit_test_block_is_left_out() {
    let text = "use super::error::X;\n#[cfg(test)]\nmod tests {\n    use crate::api::catalog::all;\n    fn f() { { } }\n}\nfn g() {}\n";
    let kept = compiled_text(text);
    assert!(!kept.contains("catalog"), "{kept}");
    assert!(kept.contains("fn g()"), "{kept}");
}
