//! `hnnc explain CODE`: the section of `docs/diagnostics.md` on one diagnostic code. The
//! page is compiled in, so the command and the documentation never disagree.

use super::EXIT_SPEC_ERRORS;
use std::process::ExitCode;

const PAGE: &str = include_str!("../../docs/diagnostics.md");

/// The text of `### CODE` up to the next heading, trimmed; `None` for an unknown code.
pub fn section(code: &str) -> Option<&'static str> {
    let code = code.trim();
    let mut start = None;
    let mut offset = 0;
    for line in PAGE.split_inclusive('\n') {
        let heading = line.trim_end();
        match start {
            None if heading.strip_prefix("### ").is_some_and(|h| h.trim().eq_ignore_ascii_case(code)) => {
                start = Some(offset);
            }
            Some(s) if heading.starts_with("## ") || heading.starts_with("### ") => {
                return Some(PAGE[s..offset].trim());
            }
            _ => {}
        }
        offset += line.len();
    }
    start.map(|s| PAGE[s..].trim())
}

pub fn explain(code: &str) -> ExitCode {
    match section(code) {
        Some(text) => {
            println!("{text}");
            ExitCode::SUCCESS
        }
        None => {
            eprintln!(
                "error: `{code}` is not a diagnostic code of hnnc; codes look like E0101 or W0002 (docs/diagnostics.md lists them)"
            );
            ExitCode::from(EXIT_SPEC_ERRORS)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::Code;

    #[test]
    fn every_code_has_a_section() {
        for code in Code::ALL {
            let text = section(code.as_str()).unwrap_or_else(|| panic!("no section for {}", code.as_str()));
            assert!(text.starts_with(&format!("### {}", code.as_str())), "{text}");
            assert!(text.len() > 20, "{text}");
            assert!(!text[4..].contains("\n### "), "{text}");
        }
    }

    #[test]
    fn unknown_codes_have_none() {
        assert!(section("E9999").is_none());
        assert!(section("").is_none());
        assert!(section("Diagnostics").is_none());
        assert_eq!(section("e0101"), section("E0101"));
    }
}
