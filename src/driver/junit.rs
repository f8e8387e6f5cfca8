//! `hnnc test --format junit`: JUnit XML for CI dashboards. One `testsuite` per spec,
//! one `testcase` per verify block with an `expect` (a `failure` when it is not met); a
//! spec that cannot run is one testcase `check` that fails (or is skipped).

use super::test::{FileOutcome, counts};
use std::fmt::Write as _;

/// XML text and attribute escaping; characters XML 1.0 cannot hold become U+FFFD.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(c),
            c if (c as u32) < 0x20 => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

pub(super) fn document(files: &[FileOutcome]) -> String {
    let (passed, failed) = counts(files);
    let total_time: f64 = files.iter().flat_map(|f| &f.blocks).map(|b| b.wall_s).sum();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        x,
        "<testsuites name=\"hnnc test\" tests=\"{}\" failures=\"{failed}\" time=\"{total_time:.3}\">",
        passed + failed
    );
    for f in files {
        let spec = esc(&f.spec);
        let cases: Vec<_> = f.blocks.iter().filter(|b| b.expect.is_some()).collect();
        let time: f64 = cases.iter().map(|b| b.wall_s).sum();
        if let Some(m) = &f.message {
            let skipped = f.status == "skip";
            let _ = writeln!(
                x,
                "  <testsuite name=\"{spec}\" tests=\"1\" failures=\"{}\" skipped=\"{}\" time=\"0\">",
                u8::from(!skipped),
                u8::from(skipped)
            );
            let _ = writeln!(x, "    <testcase name=\"check\" classname=\"{spec}\" time=\"0\">");
            let tag = if skipped { "skipped" } else { "failure" };
            let _ = writeln!(x, "      <{tag} message=\"{}\"/>", esc(m));
            let _ = writeln!(x, "    </testcase>\n  </testsuite>");
            continue;
        }
        let fails = cases.iter().filter(|b| b.met == Some(false)).count();
        let _ = writeln!(
            x,
            "  <testsuite name=\"{spec}\" tests=\"{}\" failures=\"{fails}\" skipped=\"0\" time=\"{time:.3}\">",
            cases.len()
        );
        for b in cases {
            let open = format!("    <testcase name=\"{}\" classname=\"{spec}\" time=\"{:.3}\"", esc(&b.name), b.wall_s);
            if b.met == Some(false) {
                let expect = b.expect.as_deref().unwrap_or_default();
                let message = format!("expected {expect}, got {}", b.answer);
                let _ = writeln!(x, "{open}>");
                let _ = writeln!(
                    x,
                    "      <failure message=\"{}\" type=\"unmet\">{}</failure>",
                    esc(&message),
                    esc(&b.reason)
                );
                let _ = writeln!(x, "    </testcase>");
            } else {
                let _ = writeln!(x, "{open}/>");
            }
        }
        let _ = writeln!(x, "  </testsuite>");
    }
    x.push_str("</testsuites>\n");
    x
}
