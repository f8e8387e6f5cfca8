//! The reachability engine on the shipped specs: `cargo bench --bench engine`.
//!
//! For `specs/examples/cart.hnn` and every `tests/engine/*.hnn` whose block expects a
//! SAFE verdict (`expect safe` or a safe window), every verify block is verified with
//! `partition auto` and with fixed initial cell widths 1, 0.5, 0.25 and 0.125 (normalised
//! coordinates), 3 timed runs each after one warm-up; the table gives the verdict, cells,
//! splits and the median wall time. Then cart and nonlinear (auto and fixed 0.125) run on
//! 1 and on 2 threads (a rayon pool each, 5 alternating timed runs, median), and the bench
//! panics unless the verdict and cell counts agree. Prints markdown tables
//! (`docs/performance.md`, "Verification").

use hnnc::check::model::{Expectation, Partition};
use hnnc::check::{DiskFiles, Options as CheckOptions, check_file};
use hnnc::engine::{self, BlockResult, Options};
use hnnc::nn::Network;
use hnnc::plan::ReachPlan;
use std::path::{Path, PathBuf};
use std::time::Instant;

const REPS: usize = 3;
/// Timed runs per thread count in the thread comparison (alternating).
const THREAD_REPS: usize = 5;
const WIDTHS: [f64; 4] = [1.0, 0.5, 0.25, 0.125];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The verify blocks of a spec: each plan with its networks.
type Blocks = Vec<(ReachPlan, Vec<Network>)>;

/// The plans of a spec with their networks.
fn plans(path: &Path) -> Blocks {
    let checked = check_file(path, &DiskFiles, &CheckOptions::from_env());
    assert!(!checked.has_errors(), "{} has errors: {:?}", path.display(), checked.diagnostics);
    let file = hnnc::plan::build(&checked.model, &checked.sources, &path.display().to_string());
    file.plans
        .into_iter()
        .map(|p| {
            let nets = hnnc::sim::load_networks(&p).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            (p, nets)
        })
        .collect()
}

fn expects_safe(p: &ReachPlan) -> bool {
    matches!(p.settings.expect, Some(Expectation::Safe | Expectation::Window { .. }))
}

/// The specs of the bench: cart first, then the SAFE engine specs by name.
fn specs() -> Vec<(String, Blocks)> {
    let mut out = vec![("cart".to_string(), plans(&root().join("specs/examples/cart.hnn")))];
    let mut engine: Vec<PathBuf> = std::fs::read_dir(root().join("tests/engine"))
        .expect("tests/engine")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "hnn"))
        .collect();
    engine.sort();
    for path in engine {
        let ps = plans(&path);
        if !ps.is_empty() && ps.iter().all(|(p, _)| expects_safe(p)) {
            let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            out.push((name, ps));
        }
    }
    out
}

/// One run: the result and its wall time in seconds.
fn run(plan: &ReachPlan, nets: &[Network]) -> (BlockResult, f64) {
    let t0 = Instant::now();
    let r = engine::verify(
        plan,
        nets,
        Options { time_limit_s: None, progress: None, interrupt: None, flowpipe_always: false, region: None },
    );
    (r, t0.elapsed().as_secs_f64())
}

/// One untimed warm-up run, then `REPS` timed runs: the last result and the median wall
/// time. Panics if the runs disagree.
fn median_run(plan: &ReachPlan, nets: &[Network]) -> (BlockResult, f64) {
    let mut times = Vec::with_capacity(REPS);
    let mut last: Option<BlockResult> = Some(run(plan, nets).0);
    for _ in 0..REPS {
        let (r, t) = run(plan, nets);
        if let Some(prev) = &last {
            assert_eq!((prev.verdict, prev.stats), (r.verdict, r.stats), "repeated runs disagree");
        }
        times.push(t);
        last = Some(r);
    }
    times.sort_by(f64::total_cmp);
    (last.expect("REPS > 0"), times[REPS / 2])
}

fn with_partition(plan: &ReachPlan, partition: Partition) -> ReachPlan {
    let mut p = plan.clone();
    p.settings.partition = partition;
    p
}

fn label(p: Partition) -> String {
    match p {
        Partition::Auto => "auto".into(),
        Partition::Fixed { width } => format!("fixed {width}"),
    }
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn main() {
    let start = Instant::now();
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    println!("cores: {cores}; load average before: {}", load());
    let specs = specs();
    let partitions: Vec<Partition> =
        std::iter::once(Partition::Auto).chain(WIDTHS.iter().map(|&width| Partition::Fixed { width })).collect();

    println!();
    println!("| spec | partition | verdict | cells | splits | median time (ms) |");
    println!("|---|---|---|---|---|---|");
    for (name, plans) in &specs {
        for (plan, nets) in plans {
            let block =
                if plans.len() > 1 { format!("{name} ({} on {})", plan.planner, plan.scenario) } else { name.clone() };
            for &part in &partitions {
                let (r, t) = median_run(&with_partition(plan, part), nets);
                println!(
                    "| {block} | {} | {} | {} | {} | {:.1} |",
                    label(part),
                    r.verdict.to_string().to_uppercase(),
                    r.stats.cells,
                    r.stats.splits,
                    t * 1e3
                );
            }
        }
    }

    println!();
    println!("| spec | partition | cells | 1 thread (ms) | 2 threads (ms) | speed-up (1 / 2 threads) |");
    println!("|---|---|---|---|---|---|");
    for (name, plans) in specs.iter().filter(|(n, _)| n == "cart" || n == "nonlinear") {
        for (plan, nets) in plans {
            for part in [Partition::Auto, Partition::Fixed { width: 0.125 }] {
                let plan = with_partition(plan, part);
                let pools: Vec<rayon::ThreadPool> = [1, 2]
                    .iter()
                    .map(|&n| rayon::ThreadPoolBuilder::new().num_threads(n).build().expect("rayon pool"))
                    .collect();
                // A warm-up run per pool, then the pools alternate so that drifting load
                // on the shared machine affects both alike.
                let reference: Vec<BlockResult> = pools.iter().map(|p| p.install(|| run(&plan, nets).0)).collect();
                let mut times = vec![Vec::new(); pools.len()];
                for _ in 0..THREAD_REPS {
                    for (i, pool) in pools.iter().enumerate() {
                        let (r, t) = pool.install(|| run(&plan, nets));
                        assert_eq!((r.verdict, r.stats), (reference[i].verdict, reference[i].stats));
                        times[i].push(t);
                    }
                }
                let (r1, r2) = (&reference[0], &reference[1]);
                assert_eq!(r1.verdict, r2.verdict, "{name} {}: the verdict depends on the thread count", label(part));
                assert_eq!(r1.stats, r2.stats, "{name} {}: the cell counts depend on the thread count", label(part));
                let median = |v: &mut Vec<f64>| {
                    v.sort_by(f64::total_cmp);
                    v[v.len() / 2]
                };
                let (t1, t2) = (median(&mut times[0]), median(&mut times[1]));
                println!(
                    "| {name} | {} | {} | {:.1} | {:.1} | {:.2} |",
                    label(part),
                    r1.stats.cells,
                    t1 * 1e3,
                    t2 * 1e3,
                    t1 / t2
                );
            }
        }
    }
    println!();
    println!("load average after: {}; total {:.1} s", load(), start.elapsed().as_secs_f64());
}
