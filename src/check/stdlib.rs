//! The standard modules, compiled into the binary (see `build.rs`): `import std.NAME`
//! reads them from here, so an installed `hnnc` needs no source tree. They appear under
//! the virtual folder [`ROOT`] in diagnostics (`<std>/vehicles.hnn:3:5`).

use std::path::{Component, Path, PathBuf};

include!(concat!(env!("OUT_DIR"), "/stdlib.rs"));

/// The folder the embedded modules appear in. Not a real folder: `<` cannot start a
/// module name, so no user file collides with it.
pub const ROOT: &str = "<std>";

/// The text of the embedded module at `path` (`<std>/a/b.hnn`), if there is one.
pub fn read(path: &Path) -> Option<&'static str> {
    let rel = path.strip_prefix(ROOT).ok()?;
    let key: Vec<&str> = rel
        .components()
        .map(|c| match c {
            Component::Normal(s) => s.to_str(),
            _ => None,
        })
        .collect::<Option<_>>()?;
    let key = key.join("/");
    MODULES.iter().find(|(k, _)| *k == key).map(|(_, text)| *text)
}

/// The virtual path of `std.a.b`: `<std>/a/b.hnn`.
pub fn virtual_path(parts: &[&str]) -> PathBuf {
    let mut p = PathBuf::from(ROOT);
    parts.iter().for_each(|s| p.push(s));
    p.set_extension("hnn");
    p
}

/// The module names directly in the embedded folder `dir` (`""` or `a/b`): files
/// without `.hnn` and sub-folders, sorted, once each.
pub fn names_in(dir: &str) -> Vec<String> {
    let prefix = if dir.is_empty() { String::new() } else { format!("{dir}/") };
    let mut names: Vec<String> = MODULES
        .iter()
        .filter_map(|(k, _)| k.strip_prefix(&prefix))
        .filter_map(|rest| match rest.split_once('/') {
            Some((folder, _)) => Some(folder.to_string()),
            None => rest.strip_suffix(".hnn").map(str::to_string),
        })
        .collect();
    names.sort();
    names.dedup();
    names
}

/// Writes the embedded modules under `dir` (only files whose content differs), so an
/// editor can open them; returns `dir`.
pub fn materialise(dir: &Path) -> std::io::Result<PathBuf> {
    for (rel, text) in MODULES {
        let path = dir.join(rel);
        if std::fs::read(&path).is_ok_and(|old| old == text.as_bytes()) {
            continue;
        }
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(&path, text)?;
    }
    Ok(dir.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every `.hnn` under `stdlib/` is embedded with its current text (`build.rs`).
    #[test]
    fn every_stdlib_file_is_embedded() {
        fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
            for e in std::fs::read_dir(dir).unwrap().flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(&p, out);
                } else if p.extension().is_some_and(|x| x == "hnn") {
                    out.push(p);
                }
            }
        }
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib");
        let mut files = Vec::new();
        walk(&root, &mut files);
        assert!(!files.is_empty());
        for f in &files {
            let rel = f.strip_prefix(&root).unwrap();
            let text = read(&Path::new(ROOT).join(rel));
            assert_eq!(text, Some(std::fs::read_to_string(f).unwrap().as_str()), "{} not embedded", f.display());
        }
        assert_eq!(files.len(), MODULES.len());
    }

    #[test]
    fn names_and_paths() {
        assert!(names_in("").contains(&"vehicles".to_string()));
        assert!(names_in("nowhere").is_empty());
        assert_eq!(virtual_path(&["a", "b"]), PathBuf::from("<std>/a/b.hnn"));
        assert!(read(Path::new("<std>/../vehicles.hnn")).is_none());
        assert!(read(Path::new("vehicles.hnn")).is_none());
    }
}
