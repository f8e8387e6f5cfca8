//! Differential testing of the engine (issue 14): random specs from a fixed seed, each
//! verified by `hnnc::engine::verify` and its answer checked by an independent simulator
//! (`tests/differential/`, see `tests/differential/mod.rs`): SAFE flowpipes must hold
//! every simulated trajectory and certified windows no avoided state, UNSAFE
//! counterexamples must be real, and `hnnc::sim` must agree with the independent
//! simulator; every plan is also compared with the source it was generated from.
//!
//! The fixed-seed run: 64 specs, 101 verify blocks (61 SAFE, 34 UNSAFE, 6 UNKNOWN; 34 of
//! them give some networks a method of their own), 20,200 independent trajectories (4,848
//! also replayed by `hnnc::sim`), plus 120 boundary specs (`tests/differential/boundary.rs`):
//! the whole `cargo test --release --test differential` takes 55 to 100 s of wall time on
//! the 2 shared cores (load average 3 to 4.5), about 60 s of CPU, 30 to 50 s of it in the
//! engine. `HNNC_DIFF_SPECS=N` runs another count;
//! `cargo bench --bench differential` runs any seed and many more specs.
//!
//! Every saved case (`tests/differential/cases/`, minimised from harness findings) must
//! pass the same checks as a generated spec.

#[path = "differential/mod.rs"]
mod differential;

use differential::run::{self, Config, Outcome};

/// Seed of the CI run.
const SEED: u64 = 14;
/// Specs verified in the CI run.
const SPECS: u64 = 64;
/// Boundary specs in the CI run.
const BOUNDARY: u64 = 120;

#[test]
fn precedence_is_printed() {
    use differential::expr::{E, bin, text, var};
    let x = || var("x");
    assert_eq!(text(&E::Neg(Box::new(E::Pow(Box::new(x()), 2)))), "-x^2");
    assert_eq!(text(&E::Pow(Box::new(E::Neg(Box::new(x()))), 2)), "(-x)^2");
    assert_eq!(text(&bin('-', x(), bin('-', x(), x()))), "x - (x - x)");
    assert_eq!(text(&bin('*', bin('+', x(), x()), E::Neg(Box::new(x())))), "(x + x) * -x");
}

#[test]
fn every_generated_spec_checks() {
    let root = std::env::temp_dir().join(format!("hnnc-differential-check-{}", std::process::id()));
    let mut bad = Vec::new();
    for seed in 0..300u64 {
        let dir = root.join(format!("seed-{seed}"));
        if let Err(e) = run::prepare(seed, &dir) {
            bad.push(format!("seed {seed}: {e}"));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(bad.is_empty(), "{} generated specs do not check:\n{}", bad.len(), bad.join("\n\n"));
}

#[test]
fn engine_agrees_with_independent_simulation() {
    let cfg = Config::new("ci");
    let t0 = std::time::Instant::now();
    let mut total = Outcome::default();
    let specs: u64 = std::env::var("HNNC_DIFF_SPECS").ok().and_then(|s| s.parse().ok()).unwrap_or(SPECS);
    for i in 0..specs {
        let seed = SEED * 1_000_003 + i;
        let t = std::time::Instant::now();
        let o = run::run_seed(seed, &cfg);
        eprintln!(
            "seed {seed}: {:.1} s ({:.1} s engine), {} blocks, {} safe, {} unsafe, {} unknown, {} findings",
            t.elapsed().as_secs_f64(),
            o.engine_s,
            o.blocks,
            o.safe,
            o.unsafe_,
            o.unknown,
            o.findings.len()
        );
        for f in &o.findings {
            eprintln!("  [{}] {}: {}", f.kind, f.block, f.detail);
        }
        total.add(&o);
    }
    let _ = std::fs::remove_dir_all(&cfg.root);
    eprintln!(
        "{specs} specs, {} blocks: {} SAFE, {} UNSAFE, {} UNKNOWN; {} trajectories, {} compared with hnnc::sim; {:.1} s ({:.1} s in the engine)",
        total.blocks,
        total.safe,
        total.unsafe_,
        total.unknown,
        total.trajectories,
        total.compared,
        t0.elapsed().as_secs_f64(),
        total.engine_s
    );
    assert!(total.findings.is_empty(), "{} findings (see above)", total.findings.len() + total.more);
}

/// The CI run exercises `method M for NAMES`: some of its blocks give networks methods of
/// their own (of every kind), so mixed methods meet the independent simulation there.
#[test]
fn ci_blocks_give_some_networks_a_method_of_their_own() {
    let root = std::env::temp_dir().join(format!("hnnc-differential-methods-{}", std::process::id()));
    let mut kinds = std::collections::BTreeSet::new();
    let mut blocks = 0;
    for i in 0..SPECS {
        let seed = SEED * 1_000_003 + i;
        let Ok((_, plans)) = run::prepare(seed, &root.join(format!("seed-{seed}"))) else { continue };
        for p in &plans {
            let own: Vec<_> = p.networks.iter().filter_map(|n| n.method).collect();
            blocks += usize::from(!own.is_empty());
            kinds.extend(own.iter().map(|m| format!("{m:?}").split([' ', '{']).next().unwrap_or("").to_string()));
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    eprintln!("{blocks} blocks with a network method of its own: {kinds:?}");
    assert!(blocks >= 10, "only {blocks} blocks of the CI run name a network in `method ... for`");
    assert_eq!(kinds.len(), 3, "{kinds:?}");
}

/// Boundary cases: a decimal rate, start, period or jump puts the exact extreme on the
/// unsafe set's boundary; the engine must not answer SAFE for a closed set, nor UNSAFE
/// for an open one.
#[test]
fn boundary_cases() {
    let cfg = Config::new("boundary");
    let mut total = Outcome::default();
    for seed in 0..BOUNDARY {
        let o = run::run_boundary(seed, &cfg);
        total.add(&o);
    }
    let _ = std::fs::remove_dir_all(&cfg.root);
    eprintln!(
        "{BOUNDARY} boundary specs: {} SAFE, {} UNSAFE, {} UNKNOWN ({:.1} s in the engine)",
        total.safe, total.unsafe_, total.unknown, total.engine_s
    );
    let msgs: Vec<String> = total.findings.iter().map(|f| format!("[{}] {}", f.kind, f.detail)).collect();
    assert!(msgs.is_empty(), "{}", msgs.join("\n\n"));
}

/// Prints the generated spec of `HNNC_DIFF_SEED` (and writes it with its networks to
/// `HNNC_DIFF_OUT` when set): `cargo test --release --test differential show -- --ignored --nocapture`.
#[test]
#[ignore]
fn show() {
    let seed: u64 = std::env::var("HNNC_DIFF_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(SEED * 1_000_003);
    let dir = match std::env::var_os("HNNC_DIFF_OUT") {
        Some(d) => std::path::PathBuf::from(d),
        None => std::env::temp_dir().join(format!("hnnc-differential-show-{}", std::process::id())),
    };
    match run::prepare(seed, &dir) {
        Ok((d, _)) => println!("{}", d.render()),
        Err(e) => println!("{e}"),
    }
}

fn cases_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/differential/cases")
}

#[test]
fn saved_cases() {
    let mut specs: Vec<std::path::PathBuf> = std::fs::read_dir(cases_dir())
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    specs.retain(|p| p.extension().is_some_and(|x| x == "hnn"));
    specs.sort();
    let cfg = Config::new("cases");
    let mut failed = Vec::new();
    for spec in &specs {
        let name = spec.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let o = run::run_file(spec, &cfg);
        eprintln!("{name}: {} blocks, {} safe, {} unsafe, {} unknown", o.blocks, o.safe, o.unsafe_, o.unknown);
        for f in &o.findings {
            failed.push(format!("{name} [{}] {}: {}", f.kind, f.block, f.detail));
        }
    }
    let _ = std::fs::remove_dir_all(&cfg.root);
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// Prints the boundary case of `HNNC_DIFF_SEED`:
/// `cargo test --release --test differential show_boundary -- --ignored --nocapture`.
#[test]
#[ignore]
fn show_boundary() {
    let seed: u64 = std::env::var("HNNC_DIFF_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
    let c = differential::boundary::case(seed);
    println!("{}// forbidden: {:?}", c.text, c.forbidden);
}

/// Traces one start (`HNNC_DIFF_START`, comma-separated states then parameters) of every
/// block of the generated spec `HNNC_DIFF_SEED` in the independent simulator and in
/// `hnnc::sim` (same sub-steps): `cargo test --release --test differential trace -- --ignored --nocapture`.
#[test]
#[ignore]
fn trace() {
    let seed: u64 = std::env::var("HNNC_DIFF_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(SEED * 1_000_003);
    let start: Vec<f64> =
        std::env::var("HNNC_DIFF_START").unwrap_or_default().split(',').filter_map(|v| v.trim().parse().ok()).collect();
    let dir = std::env::temp_dir().join(format!("hnnc-differential-trace-{}", std::process::id()));
    let (_, plans) = run::prepare(seed, &dir).expect("the spec checks");
    for plan in &plans {
        let sim = differential::sim::Sim::new(plan).expect("networks");
        let tr = sim.run(&start, None);
        println!(
            "{} on {}: independent (fragile from {:?}, goal {:?})",
            plan.planner, plan.scenario, tr.fragile, tr.goal
        );
        for (k, s) in tr.steps.iter().enumerate() {
            println!(
                "  step {k}: before {} after {} start {} mode {:?} inputs {:?}",
                run::show(&s.before),
                run::show(&s.after),
                run::show(&s.start),
                s.mode,
                s.inputs
            );
        }
        let nets = hnnc::sim::load_networks(plan).expect("networks");
        let mut lp = hnnc::sim::Loop::new(plan, &nets).expect("compiles");
        lp.substeps = differential::sim::SUBSTEPS;
        let (rec, v) = hnnc::sim::replay(&lp, &start);
        println!("  hnnc::sim: violation {v:?}");
        for (j, (t, x)) in rec.times.iter().zip(&rec.states).enumerate() {
            println!("  t = {t}: {} mode {:?}", run::show(x), rec.modes.get(j));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
