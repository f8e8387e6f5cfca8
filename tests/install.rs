//! An installed `hnnc` (what `cargo install --path .` gives): the binary alone, run far
//! from the source tree, still has the standard modules; and the folders of a user's own
//! modules (`--lib-path`, `HNNC_PATH`) in their search order.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-install-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `bin` in `cwd` without the developer overrides, with `env` added.
fn run(bin: &Path, cwd: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(bin);
    cmd.args(args).current_dir(cwd).env_remove("HNN_STDLIB").env_remove("HNNC_PATH");
    for (k, v) in env {
        cmd.env(k, v);
    }
    // A just-copied binary is "busy" while another test thread's fork still holds the
    // copy's write handle (until that child execs): try again briefly.
    for _ in 0..100 {
        match cmd.output() {
            Err(e) if e.raw_os_error() == Some(26) => std::thread::sleep(std::time::Duration::from_millis(20)),
            other => return other.unwrap_or_else(|e| panic!("cannot run {}: {e}", bin.display())),
        }
    }
    panic!("{} stayed busy", bin.display())
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

const BRAKE: &str = "import std.vehicles\n\
    planner Brake for DoubleIntegrator { every 0.1 s; a = -1 }\n\
    scenario Moving for DoubleIntegrator {\n  initial { x = 0; v in [0.9, 1] }\n  unsafe far { x >= 2 }\n  horizon 1 s\n}\n\
    verify Brake on Moving { expect safe }\n";

#[test]
fn a_copied_binary_verifies_a_spec_that_imports_std() {
    let root = temp_dir("copy");
    let (bin_dir, work) = (root.join("bin"), root.join("work"));
    std::fs::create_dir_all(&bin_dir).unwrap();
    std::fs::create_dir_all(&work).unwrap();
    let bin = bin_dir.join("hnnc");
    std::fs::copy(env!("CARGO_BIN_EXE_hnnc"), &bin).unwrap();
    std::fs::write(work.join("brake.hnn"), BRAKE).unwrap();
    let out = run(&bin, &work, &["verify", "brake.hnn", "--quiet"], &[]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(text(&out).contains("Brake on Moving: SAFE"), "{}", text(&out));

    // Diagnostics into a std module show its (embedded) text at its virtual path.
    std::fs::write(work.join("twice.hnn"), "import std.vehicles\nsystem Unicycle { state q; der q = 1 }\n").unwrap();
    let out = run(&bin, &work, &["check", "twice.hnn", "--color", "never"], &[]);
    assert_eq!(out.status.code(), Some(2));
    let t = text(&out);
    assert!(t.contains("E0102") && t.contains("<std>/vehicles.hnn:") && t.contains("system Unicycle {"), "{t}");

    // An unknown std module says what the standard library has.
    std::fs::write(work.join("none.hnn"), "import std.boats\n").unwrap();
    let out = run(&bin, &work, &["check", "none.hnn"], &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out).contains("the standard library has std.vehicles"), "{}", text(&out));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn lib_path_and_hnnc_path_are_searched_in_order() {
    let root = temp_dir("libpath");
    let (good, broken, work) = (root.join("good"), root.join("broken"), root.join("work"));
    for d in [&good, &broken, &work] {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(good.join("plants.hnn"), "system Point { state x; input u in [-1, 1]; der x = u }\n").unwrap();
    std::fs::write(broken.join("plants.hnn"), "system Point {\n").unwrap();
    std::fs::write(
        work.join("uses.hnn"),
        "import \"plants.hnn\"\nscenario S for Point { initial { x = 0 }; horizon 1 s }\n",
    )
    .unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_hnnc"));
    let (g, b) = (good.display().to_string(), broken.display().to_string());
    let code = |args: &[&str], env: &[(&str, &str)]| run(bin, &work, args, env).status.code();

    let out = run(bin, &work, &["check", "uses.hnn"], &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out).contains("E0104"), "{}", text(&out));
    // The flag goes before or after the command, on every command that reads specs.
    assert_eq!(code(&["check", "uses.hnn", "--lib-path", &g], &[]), Some(0));
    assert_eq!(code(&["--lib-path", &g, "check", "uses.hnn"], &[]), Some(0));
    assert_eq!(code(&["plan", "uses.hnn", "--lib-path", &g, "-o", "plan.json"], &[]), Some(0));
    // The --lib-path folders in order, then HNNC_PATH's in order.
    assert_eq!(code(&["check", "uses.hnn", "--lib-path", &b, "--lib-path", &g], &[]), Some(2));
    assert_eq!(code(&["check", "uses.hnn", "--lib-path", &g, "--lib-path", &b], &[]), Some(0));
    assert_eq!(code(&["check", "uses.hnn", "--lib-path", &g], &[("HNNC_PATH", &b)]), Some(0));
    assert_eq!(code(&["check", "uses.hnn"], &[("HNNC_PATH", &format!("{g}:{b}"))]), Some(0));
    assert_eq!(code(&["check", "uses.hnn"], &[("HNNC_PATH", &format!("{b}:{g}"))]), Some(2));
    // A file beside the importer comes first.
    std::fs::copy(good.join("plants.hnn"), work.join("plants.hnn")).unwrap();
    assert_eq!(code(&["check", "uses.hnn", "--lib-path", &b], &[]), Some(0));
    let _ = std::fs::remove_dir_all(&root);
}
