//! Settings of the whole command line (`--color`, `--lib-path`), set once by `main.rs`
//! before the command runs, so each command's signature stays its own.

use crate::check::Options;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::OnceLock;

/// `--color`: when human output on standard error gets terminal colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Colour {
    /// On a terminal, unless `NO_COLOR` is set (and not empty).
    #[default]
    Auto,
    Always,
    Never,
}

#[derive(Debug, Clone, Default)]
pub struct Settings {
    pub colour: Colour,
    /// `--lib-path` folders, searched before `HNNC_PATH`'s.
    pub lib_path: Vec<PathBuf>,
}

static SETTINGS: OnceLock<Settings> = OnceLock::new();

/// Sets the settings; the first call wins (later ones are ignored).
pub fn configure(settings: Settings) {
    let _ = SETTINGS.set(settings);
}

fn settings() -> Settings {
    SETTINGS.get().cloned().unwrap_or_default()
}

/// Whether standard error gets colours.
pub fn colour_stderr() -> bool {
    colour_for(settings().colour, std::io::stderr().is_terminal(), std::env::var_os("NO_COLOR"))
}

/// The `--color` rule: `always` and `never` win; `auto` needs a terminal and no
/// non-empty `NO_COLOR` (no-color.org).
fn colour_for(choice: Colour, terminal: bool, no_color: Option<std::ffi::OsString>) -> bool {
    match choice {
        Colour::Always => true,
        Colour::Never => false,
        Colour::Auto => terminal && no_color.is_none_or(|v| v.is_empty()),
    }
}

/// A progress bar's template (indicatif), with colours when standard error gets them.
pub fn progress_template(plain: &str) -> String {
    if colour_stderr() {
        plain.replace("{prefix}", "{prefix:.bold}").replace("{bar:30}", "{bar:30.cyan/blue}")
    } else {
        plain.to_string()
    }
}

/// The checker's options: `HNN_STDLIB`, then `--lib-path` before `HNNC_PATH`.
pub fn check_options() -> Options {
    let mut options = Options::from_env();
    options.lib_path.splice(0..0, settings().lib_path);
    options
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_rule() {
        use Colour::*;
        assert!(colour_for(Auto, true, None));
        assert!(!colour_for(Auto, false, None));
        assert!(!colour_for(Auto, true, Some("1".into())));
        assert!(colour_for(Auto, true, Some("".into())));
        assert!(colour_for(Always, false, Some("1".into())));
        assert!(!colour_for(Never, true, None));
    }
}
