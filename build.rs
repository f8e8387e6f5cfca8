//! Embeds the standard modules (`stdlib/**/*.hnn`) in the binary, so an installed `hnnc`
//! needs no source tree: writes `$OUT_DIR/stdlib.rs`, a table of `include_str!`s.

use std::path::{Path, PathBuf};

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib");
    // A folder here makes cargo rerun this script when any file under it changes.
    println!("cargo:rerun-if-changed=stdlib");
    let mut files = Vec::new();
    collect(&root, &mut files);
    files.sort();
    let mut out = String::from("/// Every standard module: its path under `stdlib/` (with `/`) and its text.\n");
    out.push_str("pub static MODULES: &[(&str, &str)] = &[\n");
    for f in &files {
        let rel: Vec<String> = match f.strip_prefix(&root) {
            Ok(r) => r.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect(),
            Err(_) => continue,
        };
        out.push_str(&format!("    ({:?}, include_str!({:?})),\n", rel.join("/"), f.display().to_string()));
    }
    out.push_str("];\n");
    let dest = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("stdlib.rs");
    std::fs::write(dest, out).expect("cannot write the stdlib table");
}

/// The `.hnn` files under `dir`, recursively.
fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let path = e.path();
        if path.is_dir() {
            collect(&path, out);
        } else if path.extension().is_some_and(|x| x == "hnn") {
            out.push(path);
        }
    }
}
