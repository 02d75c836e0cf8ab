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
