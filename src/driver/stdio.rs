//! `-` on the command line: standard input for a spec (`check -`, `plan -`, `verify -`),
//! standard output for `--report -` and `-o -`.

use crate::check::files::MAX_FILE_BYTES;
use crate::check::{self, Checked, DiskFiles, MemFiles};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The name diagnostics and the report give a spec read from standard input. Its folder
/// is the working directory, so imports and network files resolve from there.
pub const STDIN_NAME: &str = "<stdin>";

/// Whether a path argument is `-`.
pub fn is_dash(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// How a spec argument is named in output: `<stdin>` for `-`.
pub fn spec_name(spec: &Path) -> String {
    if is_dash(spec) { STDIN_NAME.to_string() } else { spec.display().to_string() }
}

/// Standard input, read once (a spec may be checked more than once per run).
fn stdin_bytes() -> &'static Result<Vec<u8>, String> {
    static BYTES: OnceLock<Result<Vec<u8>, String>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let mut bytes = Vec::new();
        // One byte over the limit tells a too-large input from one at the limit.
        match std::io::stdin().lock().take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes) {
            Ok(_) if bytes.len() as u64 > MAX_FILE_BYTES => {
                Err(format!("standard input is over the {MAX_FILE_BYTES}-byte limit"))
            }
            Ok(_) => Ok(bytes),
            Err(e) => Err(format!("cannot read standard input: {e}")),
        }
    })
}

/// Checks `spec`, from standard input when it is `-`; a read error becomes the usual
/// "cannot read" diagnostic of the loader.
pub fn check_spec(spec: &Path) -> Checked {
    let options = super::check_options();
    if !is_dash(spec) {
        return check::check_file(spec, &DiskFiles, &options);
    }
    let mut files = MemFiles::over(&DiskFiles);
    if let Ok(bytes) = stdin_bytes() {
        files.insert(STDIN_NAME, bytes.clone());
    }
    check::check_file(&PathBuf::from(STDIN_NAME), &files, &options)
}

/// Where a document goes: `None` or `-` is standard output.
pub fn write_document(path: Option<&Path>, text: &str) -> Result<(), String> {
    match path {
        None => {
            println!("{text}");
            Ok(())
        }
        Some(p) if is_dash(p) => {
            println!("{text}");
            Ok(())
        }
        Some(p) => std::fs::write(p, format!("{text}\n")).map_err(|e| format!("cannot write `{}`: {e}", p.display())),
    }
}
