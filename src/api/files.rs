//! Configuration folders: the fleet (`fleet.dir`) and the sites (`sites.dir`) are folders of
//! `*.toml` files, one class or one bridge each, read the same way.

use std::path::Path;

/// The `*.toml` files of `dir`, sorted by name, as (path, text); on failure, the path at fault
/// (the folder or a file) and why.
pub fn toml_files(dir: &Path) -> Result<Vec<(String, String)>, (String, std::io::Error)> {
    let at = |p: &Path| p.display().to_string();
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| (at(dir), e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| std::fs::read_to_string(p).map(|t| (at(p), t)).map_err(|e| (at(p), e)))
        .collect()
}

/// What a name in a configuration file may be (a vehicle class's, a site's): 1 to 64 lower-case
/// ASCII letters, digits and '-', so that it is a path segment and a metric label as it stands.
pub const NAME_ALLOWED: &str = "lower case letters, digits and '-', 1 to 64 characters";

/// Whether `name` is a configuration name ([`NAME_ALLOWED`]).
pub fn is_config_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_name_is_lower_case_ascii_digits_and_dashes_up_to_64() {
        for good in ["xu-guo-truck", "a", "bridge-2", &"x".repeat(64)] {
            assert!(is_config_name(good), "{good}");
        }
        for bad in ["", "Bridge", "my bridge", "brücke", "a_b", "a/b", &"x".repeat(65)] {
            assert!(!is_config_name(bad), "{bad}");
        }
    }
}
