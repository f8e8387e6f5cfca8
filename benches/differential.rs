//! The differential harness of `tests/differential.rs` at scale:
//! `cargo bench --bench differential -- [--seed S] [--specs N] [--threads T] [--timeout SECS]
//! [--verbose]` (or `HNNC_DIFF_SEED`, `HNNC_DIFF_SPECS`).
//! Spec `i` is generated from seed `S + i`;
//! without a seed, one is taken from the clock and printed. Every spec runs in a child
//! process of this binary (`--worker SEED`), killed after `--timeout` seconds (default
//! 300), so that an engine that does not return is reported instead of stalling the run.
//!
//! Each worker also runs the boundary case of its seed (`tests/differential/boundary.rs`).
//! Prints one line per spec with findings (every spec with `--verbose`), then a summary:
//! specs, blocks, SAFE/UNSAFE/UNKNOWN counts, trajectories, the constructs covered, and
//! every finding with its seed. Reproduce a spec with
//! `cargo bench --bench differential -- --seed SEED --specs 1 --verbose`; print it with
//! `HNNC_DIFF_SEED=SEED cargo test --release --test differential show -- --ignored --nocapture`.

#[path = "../tests/differential/mod.rs"]
mod differential;

use differential::run::{self, Config, Finding, Outcome};
use std::collections::BTreeMap;
use std::io::Read as _;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('\n', "\\n").replace('\t', "\\t")
}

fn unescape(s: &str) -> String {
    let mut out = String::new();
    let mut it = s.chars();
    while let Some(c) = it.next() {
        if c == '\\' {
            match it.next() {
                Some('n') => out.push('\n'),
                Some('t') => out.push('\t'),
                Some(o) => out.push(o),
                None => {}
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// The child: runs one spec and writes its outcome on stdout, one record a line.
fn worker(seed: u64) {
    let cfg = Config::new(&format!("bench-{seed}"));
    let mut o = run::run_seed(seed, &cfg);
    let b = run::run_boundary(seed, &cfg);
    let _ = std::fs::remove_dir_all(&cfg.root);
    println!("BOUNDARY\t{}\t{}\t{}\t{}", b.blocks, b.safe, b.unsafe_, b.unknown);
    o.findings.extend(b.findings);
    println!(
        "RESULT\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
        o.blocks, o.safe, o.unsafe_, o.unknown, o.trajectories, o.compared, o.engine_s, o.more
    );
    for f in &o.features {
        println!("FEATURE\t{f}");
    }
    for f in &o.findings {
        println!("FINDING\t{}\t{}\t{}", f.kind, escape(&f.block), escape(&f.detail));
    }
}

const KINDS: [&str; 11] = [
    "flowpipe",
    "unsafe",
    "reach",
    "window",
    "counterexample",
    "sim",
    "plan",
    "generator",
    "boundary",
    "hang",
    "crash",
];

fn kind(k: &str) -> &'static str {
    KINDS.iter().copied().find(|x| *x == k).unwrap_or("crash")
}

fn feature(f: &str) -> Option<&'static str> {
    const NAMES: [&str; 26] = [
        "min/max",
        "clamp",
        "abs",
        "elseif",
        "if",
        "non-linear",
        "param",
        "saturation",
        "two clocks",
        "updates",
        "same-step updates",
        "update at t = 0",
        "network list",
        "argmax",
        "expert rules",
        "trigger once",
        "trigger every",
        "trigger on update",
        "unsafe",
        "goal",
        "reach",
        "window",
        "expect window",
        "decimal period",
        "planner resets",
        "two blocks",
    ];
    NAMES.iter().copied().find(|n| *n == f)
}

/// Runs spec `seed` and its boundary case in a child process (a `hang` or `crash` finding
/// when it gives no result): the spec's outcome (with both's findings), and the boundary
/// case's verdict counts.
fn child(exe: &str, seed: u64, timeout: Duration) -> (Outcome, Outcome) {
    let mut o = Outcome::default();
    let mut b = Outcome::default();
    let spawned =
        Command::new(exe).args(["--worker", &seed.to_string()]).stdout(Stdio::piped()).stderr(Stdio::null()).spawn();
    let mut ch = match spawned {
        Ok(c) => c,
        Err(e) => {
            o.findings.push(Finding {
                kind: "crash",
                block: String::new(),
                detail: format!("cannot run a worker: {e}"),
            });
            return (o, b);
        }
    };
    let t0 = Instant::now();
    let status = loop {
        match ch.try_wait() {
            Ok(Some(s)) => break Some(s),
            Ok(None) if t0.elapsed() > timeout => {
                let _ = ch.kill();
                let _ = ch.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(_) => break None,
        }
    };
    let mut text = String::new();
    if let Some(mut out) = ch.stdout.take() {
        let _ = out.read_to_string(&mut text);
    }
    let mut finished = false;
    for line in text.lines() {
        let f: Vec<&str> = line.split('\t').collect();
        match f.first().copied() {
            Some("RESULT") if f.len() == 9 => {
                finished = true;
                let n = |i: usize| f[i].parse::<usize>().unwrap_or(0);
                o.blocks = n(1);
                o.safe = n(2);
                o.unsafe_ = n(3);
                o.unknown = n(4);
                o.trajectories = n(5);
                o.compared = n(6);
                o.engine_s = f[7].parse().unwrap_or(0.0);
                o.more = n(8);
            }
            Some("BOUNDARY") if f.len() == 5 => {
                let n = |i: usize| f[i].parse::<usize>().unwrap_or(0);
                b.blocks = n(1);
                b.safe = n(2);
                b.unsafe_ = n(3);
                b.unknown = n(4);
            }
            Some("FEATURE") if f.len() == 2 => o.features.extend(feature(f[1])),
            Some("FINDING") if f.len() == 4 => {
                o.findings.push(Finding { kind: kind(f[1]), block: unescape(f[2]), detail: unescape(f[3]) })
            }
            _ => {}
        }
    }
    if !finished {
        let detail = match status {
            None => format!("no answer within {} s (killed)", timeout.as_secs()),
            Some(s) => format!("the worker failed ({s})"),
        };
        o.findings.push(Finding {
            kind: if status.is_none() { "hang" } else { "crash" },
            block: String::new(),
            detail,
        });
    }
    (o, b)
}

fn main() {
    // `cargo bench` passes `--bench`; unknown arguments are ignored.
    let args: Vec<String> = std::env::args().collect();
    if let Some(seed) = arg(&args, "--worker").and_then(|s| s.parse().ok()) {
        worker(seed);
        return;
    }
    let env = |k: &str| std::env::var(k).ok();
    let seed: u64 =
        arg(&args, "--seed").or_else(|| env("HNNC_DIFF_SEED")).and_then(|s| s.parse().ok()).unwrap_or_else(|| {
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(1, |d| d.as_secs())
        });
    let specs: u64 =
        arg(&args, "--specs").or_else(|| env("HNNC_DIFF_SPECS")).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let threads: usize = arg(&args, "--threads").and_then(|s| s.parse().ok()).unwrap_or(1).max(1);
    let timeout = Duration::from_secs(arg(&args, "--timeout").and_then(|s| s.parse().ok()).unwrap_or(300));
    let verbose = args.iter().any(|a| a == "--verbose");
    let exe = args.first().cloned().unwrap_or_default();
    println!("differential: {specs} specs from seed {seed}, {threads} at a time");
    let t0 = Instant::now();
    let next = AtomicU64::new(0);
    let total = Mutex::new(Outcome::default());
    let boundary = Mutex::new(Outcome::default());
    let features: Mutex<BTreeMap<&'static str, u64>> = Mutex::new(BTreeMap::new());
    let failing: Mutex<Vec<(u64, Vec<Finding>)>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= specs {
                        break;
                    }
                    let spec_seed = seed.wrapping_add(i);
                    let (o, b) = child(&exe, spec_seed, timeout);
                    if let Ok(mut t) = boundary.lock() {
                        t.add(&b);
                    }
                    if verbose || !o.findings.is_empty() {
                        println!(
                            "seed {spec_seed}: {} blocks, {} safe, {} unsafe, {} unknown, {} findings",
                            o.blocks,
                            o.safe,
                            o.unsafe_,
                            o.unknown,
                            o.findings.len() + o.more
                        );
                        for f in &o.findings {
                            println!("  [{}] {}: {}", f.kind, f.block, f.detail);
                        }
                    }
                    if let Ok(mut m) = features.lock() {
                        for f in &o.features {
                            *m.entry(f).or_default() += 1;
                        }
                    }
                    if !o.findings.is_empty()
                        && let Ok(mut v) = failing.lock()
                    {
                        v.push((spec_seed, o.findings.clone()));
                    }
                    if let Ok(mut t) = total.lock() {
                        t.add(&o);
                    }
                    if (i + 1).is_multiple_of(100) {
                        println!("... {} specs, {:.0} s", i + 1, t0.elapsed().as_secs_f64());
                    }
                }
            });
        }
    });
    let total = total.into_inner().unwrap_or_default();
    let secs = t0.elapsed().as_secs_f64();
    println!("\n## Summary (seed {seed})\n");
    println!(
        "| specs | blocks | SAFE | UNSAFE | UNKNOWN | trajectories | compared with hnnc::sim | wall s | engine s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    println!(
        "| {specs} | {} | {} | {} | {} | {} | {} | {secs:.0} | {:.0} |",
        total.blocks, total.safe, total.unsafe_, total.unknown, total.trajectories, total.compared, total.engine_s
    );
    let b = boundary.into_inner().unwrap_or_default();
    println!(
        "\nBoundary cases (exact extreme on a closed or open unsafe set): {} blocks, {} SAFE, {} UNSAFE, {} UNKNOWN",
        b.blocks, b.safe, b.unsafe_, b.unknown
    );
    println!("\nConstructs (specs using each):");
    for (f, n) in features.into_inner().unwrap_or_default() {
        println!("- {f}: {n}");
    }
    let mut failing = failing.into_inner().unwrap_or_default();
    failing.sort_by_key(|f| f.0);
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for (_, fs) in &failing {
        for f in fs {
            *kinds.entry(f.kind).or_default() += 1;
        }
    }
    println!("\nFindings: {} in {} specs {kinds:?}", total.findings.len() + total.more, failing.len());
    for (s, fs) in &failing {
        // One line per block and kind: how many, and the first.
        let mut seen: Vec<(&str, &str, usize, &str)> = Vec::new();
        for f in fs {
            match seen.iter_mut().find(|x| x.0 == f.kind && x.1 == f.block) {
                Some(x) => x.2 += 1,
                None => seen.push((f.kind, &f.block, 1, f.detail.lines().next().unwrap_or(""))),
            }
        }
        for (kind, block, n, first) in seen {
            println!("- seed {s} [{kind}] {block}: {n} x, first: {first}");
        }
    }
}
