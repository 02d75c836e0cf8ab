//! The crate's layers, checked from its source text: `model` imports neither `api`, `store`
//! nor `service`, `store` neither `api` nor `service`, `api` never imports `service`, and within `api` every module imports only modules
//! below it in [`API_LAYERS`]. A strict order has no cycle, so an import that points up or
//! closes a cycle fails here, naming the file, the module it reaches and both layers.
//!
//! Only what is compiled into the library counts: comments and `#[cfg(test)] mod tests` blocks
//! are left out (a unit test may drive an operation from a module below it).
//!
//! The same reading holds the source to a size a reader takes in: no function over
//! [`MAX_FUNCTION_LINES`] lines and no file over [`MAX_FILE_LINES`] (a module's unit tests go in
//! its `tests.rs`, which is exempt).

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

/// The longest function, in lines from its `fn` to its closing brace.
const MAX_FUNCTION_LINES: usize = 120;

/// The longest source file, in lines; a `tests.rs` of unit tests is exempt.
const MAX_FILE_LINES: usize = 600;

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
            ("model", "api" | "service" | "store") => {
                violation(target.into(), "the model imports neither api, store nor service".into())
            }
            ("store", "api" | "service") => violation(
                target.into(),
                "the store knows the model only, not requests or HTTP".into(),
            ),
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
    let found = check_file(
        "store/sqlite.rs",
        &api(&["store", "sqlite"]),
        "use crate::api::sites::Site;",
        &none,
    );
    assert_eq!(found.len(), 1);
    let found = check_file(
        "model/operating/window.rs",
        &api(&["model", "operating", "window"]),
        "use crate::store::Store;",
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

/// The text with every string, byte string and character literal emptied (`""`, `''`), so
/// that the braces left are the code's.
fn without_literals(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        // A raw string: r"…", r#"…"#, br"…".
        if c == 'r' && (i == 0 || !(chars[i - 1].is_alphanumeric() || chars[i - 1] == '_') || chars[i - 1] == 'b') {
            let mut j = i + 1;
            while j < chars.len() && chars[j] == '#' {
                j += 1;
            }
            if j < chars.len() && chars[j] == '"' {
                let hashes = j - i - 1;
                let mut k = j + 1;
                while k < chars.len()
                    && !(chars[k] == '"' && chars[k + 1..].iter().take(hashes).filter(|h| **h == '#').count() == hashes)
                {
                    k += 1;
                }
                out.push_str("\"\"");
                i = k + 1 + hashes;
                continue;
            }
        }
        if c == '"' {
            let mut k = i + 1;
            while k < chars.len() && chars[k] != '"' {
                k += if chars[k] == '\\' { 2 } else { 1 };
            }
            out.push_str("\"\"");
            i = k + 1;
            continue;
        }
        // A character literal ('x', '\n', '\u{…}'), not a lifetime ('a).
        if c == '\'' {
            let close = if chars.get(i + 1) == Some(&'\\') {
                (i + 2..chars.len().min(i + 12)).find(|&k| chars[k] == '\'')
            } else {
                (chars.get(i + 2) == Some(&'\'')).then_some(i + 2)
            };
            if let Some(k) = close {
                out.push_str("''");
                i = k + 1;
                continue;
            }
        }
        out.push(c);
        i += 1;
    }
    out
}

/// Whether a line opens a function: `fn`, after any of `pub(…)`, `const`, `async`, `unsafe`.
fn opens_function(line: &str) -> bool {
    let mut rest = line.trim_start();
    loop {
        if let Some(r) = rest.strip_prefix("pub(") {
            rest = r.split_once(')').map_or("", |(_, after)| after).trim_start();
        } else if let Some(r) = ["pub ", "const ", "async ", "unsafe ", "default "]
            .iter()
            .find_map(|k| rest.strip_prefix(k))
        {
            rest = r.trim_start();
        } else {
            break;
        }
    }
    rest.strip_prefix("fn ")
        .is_some_and(|r| r.starts_with(|c: char| c.is_alphabetic() || c == '_'))
}

/// The functions of `text` longer than `max` lines: (the line it opens on, its length).
fn long_functions(text: &str, max: usize) -> Vec<(usize, usize)> {
    let lines: Vec<String> = compiled_lines(text);
    let mut found = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        if !opens_function(line) {
            continue;
        }
        let mut depth = 0i64;
        let mut opened = false;
        for (end, l) in lines.iter().enumerate().skip(start) {
            if !opened && l.trim_end().ends_with(';') && !l.contains('{') {
                break; // a declaration without a body
            }
            for c in l.chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if opened && depth == 0 {
                let length = end - start + 1;
                if length > max {
                    found.push((start + 1, length));
                }
                break;
            }
        }
    }
    found
}

/// The lines of `text` without comments and literals, line for line.
fn compiled_lines(text: &str) -> Vec<String> {
    let mut lines = Vec::new();
    for line in without_literals(text).lines() {
        lines.push(match line.find("//") {
            Some(i) => line[..i].to_string(),
            None => line.to_string(),
        });
    }
    lines
}

#[test]
fn no_function_or_file_is_too_long() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut found = Vec::new();
    for path in files {
        let text = fs::read_to_string(&path).expect("a source file");
        let relative = path.strip_prefix(&src).expect("under src").display().to_string();
        let lines = text.lines().count();
        if lines > MAX_FILE_LINES && path.file_name().is_some_and(|n| n != "tests.rs") {
            found.push(format!("  {relative}: {lines} lines (at most {MAX_FILE_LINES})"));
        }
        for (line, length) in long_functions(&text, MAX_FUNCTION_LINES) {
            found.push(format!(
                "  {relative}:{line}: a function of {length} lines (at most {MAX_FUNCTION_LINES})"
            ));
        }
    }
    assert!(found.is_empty(), "too long:\n{}", found.join("\n"));
}

#[test]
fn a_long_function_is_found_and_literals_do_not_count() {
    let body = "    let x = 1;\n".repeat(5);
    let text = format!("pub(crate) fn long() {{\n{body}}}\nfn short() {{ let s = \"}}}}\"; let c = '}}'; }}\n");
    assert_eq!(long_functions(&text, 6), vec![(1, 7)]);
    assert_eq!(long_functions(&text, 7), vec![]);
    // Braces in strings, raw strings and characters are not the code's; a lifetime is no literal.
    let tricky = "fn f<'a>(x: &'a str) -> &'a str {\n    let _ = (\"{\", r#\"{\"#, '{', b'{');\n    x\n}\n";
    assert_eq!(long_functions(tricky, 3), vec![(1, 4)]);
    assert_eq!(long_functions(tricky, 4), vec![]);
    assert!(opens_function("    pub(in crate::model) const unsafe fn g() {"));
    assert!(!opens_function("    let fn_name = 1;"));
}
