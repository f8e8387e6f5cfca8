//! Peer benchmarks (issue 9): runs every verify block of `specs/benchmarks/*.hnn` with a 60 s
//! time limit and writes `docs/benchmarks.md`, next to POLAR's and ReachNN*'s published
//! verdicts and times from `../shared/peers/results/`.
//!
//! `cargo bench --bench peers`. Without `../shared/peers` (a user's clone has none: the
//! ReachNN networks may not be copied into the repository) it prints why and exits 0.
//! `HNNC_PEERS_FILTER=b1` runs only the spec files whose name contains the text and then
//! prints the table without writing the document.

use hnnc::engine::{self, Options, Verdict};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

const TIME_LIMIT_S: f64 = 60.0;

/// One measured row.
struct Row {
    file: String,
    block: String,
    bench: String,
    net: String,
    verdict: String,
    time_s: f64,
    cells: usize,
    splits: usize,
    note: String,
}

/// A small CSV reader (the peer files have quoted fields only in benchmarks.csv, which this
/// does not read); returns the header and the rows.
fn csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut lines = text.lines();
    let Some(head) = lines.next() else { return Vec::new() };
    let names: Vec<String> = head.split(',').map(|s| s.trim().trim_matches('"').to_string()).collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| names.iter().cloned().zip(l.split(',').map(|s| s.trim().to_string())).collect())
        .collect()
}

/// The published numbers, keyed by (benchmark, network) as the rows name them.
struct Peers {
    committed: Vec<BTreeMap<String, String>>,
    local: Vec<BTreeMap<String, String>>,
    atva: Vec<BTreeMap<String, String>>,
    reachnn: Vec<BTreeMap<String, String>>,
}

fn atva_activation(net: &str) -> &'static str {
    match net {
        "relu" => "ReLU",
        "sigmoid" => "sigmoid",
        "tanh" => "tanh",
        "relu_tanh" => "ReLU+tanh",
        "relu_sigmoid" => "ReLU+sigmoid",
        _ => "",
    }
}

impl Peers {
    fn load(peers: &Path) -> Peers {
        let r = peers.join("results");
        Peers {
            committed: csv(&r.join("polar_tool_committed_outputs.csv")),
            local: csv(&r.join("polar_local_wall.csv")),
            atva: csv(&r.join("polar_atva_table1.csv")),
            reachnn: csv(&r.join("reachnnstar_table1.csv")),
        }
    }

    fn committed_file(&self, path: &str) -> String {
        self.committed
            .iter()
            .find(|m| m.get("path_in_ChaoHuang2018/POLAR_Tool@85ffba6").map(String::as_str) == Some(path))
            .map(|m| {
                let t: f64 = m.get("running_time_s").and_then(|s| s.parse().ok()).unwrap_or(f64::NAN);
                format!("{} {:.2}", m.get("verdict_line").map(String::as_str).unwrap_or("?"), t.abs())
            })
            .unwrap_or_else(|| "-".to_string())
    }

    /// POLAR's committed result file (symbolic remainder on where both exist).
    fn committed(&self, bench: &str, net: &str) -> String {
        match (bench, net) {
            (b, n) if b.starts_with('B') => {
                let k = &b[1..];
                self.committed_file(&format!("examples/benchmark{k}/outputs/reachnn_benchmark_{k}_{n}_1.txt"))
            }
            ("ACC", "tanh") => format!("{} ¹", self.committed_file("ARCH-COMP22/ACC/outputs/acc_50_1.txt")),
            ("TORA", "relu") => format!(
                "{} / {} ²",
                self.committed_file("ARCH-COMP22/Sherlock-B9/outputs/reachnn_benchmark_6__0.txt"),
                self.committed_file("ARCH-COMP22/Sherlock-B9/outputs/reachnn_benchmark_6__1.txt")
            ),
            ("TORA-H", "relu_tanh") => {
                self.committed_file("ARCH-COMP22/TORA-Hetero/outputs/Tora_Hetero_nn_6_relu_tanh_1.txt")
            }
            ("TORA-H", "sigmoid") => {
                self.committed_file("ARCH-COMP22/TORA-Hetero/outputs/Tora_Hetero_nn_6_sigmoid_1.txt")
            }
            ("UNI", _) => self.committed_file("ARCH-COMP22/Sherlock-B10/outputs/B10_controllerB_POLAR_1.txt"),
            ("SP", _) => self.committed_file("ARCH-COMP22/Single_Pendulum/outputs/Single_Pendulum_1.txt"),
            _ => "-".to_string(),
        }
    }

    fn local(&self, bench: &str, net: &str) -> String {
        reachnn_row(&self.local, bench, "network", net)
            .map(|m| format!("{} {}", m["verdict"], m["median_wall_s"]))
            .unwrap_or_else(|| "-".to_string())
    }

    fn atva(&self, bench: &str, net: &str) -> String {
        reachnn_row(&self.atva, bench, "activation", atva_activation(net))
            .map(|m| m["POLAR_s"].clone())
            .unwrap_or_else(|| "-".to_string())
    }

    fn reachnn(&self, bench: &str, net: &str) -> String {
        reachnn_row(&self.reachnn, bench, "activation", atva_activation(net))
            .map(|m| {
                let after = m.get("verdict_after_KD").filter(|s| !s.is_empty());
                let t = m.get("time_ReachNNstar_s").cloned().unwrap_or_default();
                match after {
                    Some(a) => format!("{} → {a} (KD) {t}", m["verdict_before_KD"]),
                    None => format!("{} {t}", m["verdict_before_KD"]),
                }
            })
            .unwrap_or_else(|| "-".to_string())
    }
}

/// The row of a ReachNN table (`B1`..`B6` rows only) for the benchmark and `column = value`.
fn reachnn_row<'a>(
    rows: &'a [BTreeMap<String, String>],
    bench: &str,
    column: &str,
    value: &str,
) -> Option<&'a BTreeMap<String, String>> {
    let k = bench.strip_prefix('B')?;
    rows.iter()
        .find(|m| m.get("benchmark").map(String::as_str) == Some(k) && m.get(column).map(String::as_str) == Some(value))
}

/// (benchmark id, network) of a block, from the spec file's stem, the planner's and the
/// scenario's names (VerticalCAS has one planner of nine ReLU networks and one scenario per
/// initial climb rate).
fn label(file: &str, planner: &str, scenario: &str) -> (String, String) {
    let net = planner.strip_prefix("C_").unwrap_or(planner).to_string();
    if let Some(k) = file.strip_prefix("reachnn_b") {
        return (format!("B{k}"), net);
    }
    match file {
        "acc" => ("ACC".into(), net),
        "tora" if net == "relu" => ("TORA".into(), net),
        "tora" if net == "relutanh" => ("TORA-H".into(), "relu_tanh".into()),
        "tora" => ("TORA-H".into(), net),
        "unicycle" => ("UNI".into(), "relu".into()),
        "single_pendulum" => ("SP".into(), "relu".into()),
        "vertical_cas" => ("VCAS".into(), format!("relu ×9, {scenario}")),
        _ => (file.to_string(), net),
    }
}

fn shorten(s: &str, n: usize) -> String {
    let s = s.replace('|', "/").replace('\n', " ");
    if s.chars().count() <= n { s } else { format!("{}…", s.chars().take(n).collect::<String>()) }
}

fn run_file(path: &Path, rows: &mut Vec<Row>) {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("?").to_string();
    let checked = hnnc::check::check_file(path, &hnnc::check::DiskFiles, &hnnc::check::Options::from_env());
    if checked.has_errors() {
        eprintln!("{stem}: check failed: {:?}", checked.diagnostics);
        rows.push(Row {
            file: stem.clone(),
            block: "-".into(),
            bench: stem,
            net: "-".into(),
            verdict: "ERROR".into(),
            time_s: 0.0,
            cells: 0,
            splits: 0,
            note: "the spec does not check".into(),
        });
        return;
    }
    let spec = path.to_string_lossy().to_string();
    for plan in hnnc::plan::build(&checked.model, &checked.sources, &spec).plans {
        let block = format!("{} on {}", plan.planner, plan.scenario);
        let (bench, net) = label(&stem, &plan.planner, &plan.scenario);
        eprint!("{stem}: {block} ... ");
        let start = Instant::now();
        let row = match hnnc::sim::load_networks(&plan) {
            Err(e) => Row {
                file: stem.clone(),
                block: block.clone(),
                bench,
                net,
                verdict: "ERROR".into(),
                time_s: 0.0,
                cells: 0,
                splits: 0,
                note: shorten(&e, 200),
            },
            Ok(nets) => {
                let r = engine::verify(
                    &plan,
                    &nets,
                    Options { time_limit_s: Some(TIME_LIMIT_S), progress: None, flowpipe_always: false },
                );
                let time_s = start.elapsed().as_secs_f64();
                let note = match (&r.verdict, &r.unknown) {
                    (Verdict::Safe, _) => String::new(),
                    (_, Some(u)) => {
                        let why = u.why.to_string();
                        let stopped = if u.stopped == why { String::new() } else { format!("; {}", u.stopped) };
                        shorten(
                            &format!(
                                "step {} of {} (t in [{:.3}, {:.3}] s): {why}{stopped}",
                                u.step,
                                plan.setup.horizon_steps,
                                u.time.lo(),
                                u.time.hi()
                            ),
                            240,
                        )
                    }
                    (_, None) => {
                        let start = r.counterexample.as_ref().map(|c| {
                            let x: Vec<String> = c.initial.iter().map(|v| format!("{v:.4}")).collect();
                            format!(" (counterexample from [{}], t = {} s)", x.join(", "), c.at)
                        });
                        shorten(&format!("{}{}", r.reason, start.unwrap_or_default()), 300)
                    }
                };
                Row {
                    file: stem.clone(),
                    block: block.clone(),
                    bench,
                    net,
                    verdict: r.verdict.to_string().to_uppercase(),
                    time_s,
                    cells: r.stats.cells,
                    splits: r.stats.splits,
                    note,
                }
            }
        };
        eprintln!("{} in {:.2} s ({} cells)", row.verdict, row.time_s, row.cells);
        rows.push(row);
    }
}

fn command(cmd: &str, args: &[&str]) -> String {
    std::process::Command::new(cmd)
        .args(args)
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "?".to_string())
}

fn render(rows: &[Row], peers: &Peers, done: bool) -> String {
    let mut s = String::new();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "?".to_string());
    let _ = writeln!(s, "# Peer benchmarks: hnnc vs POLAR and ReachNN*\n");
    let _ = writeln!(
        s,
        "Produced by `cargo bench --bench peers` (`benches/peers.rs`) from the specs in\n\
         `specs/benchmarks/`; do not edit by hand. Every verify block runs with a {TIME_LIMIT_S:.0} s time\n\
         limit through the library (`hnnc::engine::verify`).{}\n",
        if done { "" } else { " **Partial: the run was still going when this was written.**" }
    );
    let _ = writeln!(
        s,
        "- Machine: {} cores (`nproc`), {cpu}; date {}; hnnc {} (`git rev-parse --short HEAD`: {}).",
        command("nproc", &[]),
        command("date", &["-u", "+%Y-%m-%d %H:%M UTC"]),
        env!("CARGO_PKG_VERSION"),
        command("git", &["rev-parse", "--short", "HEAD"]),
    );
    let _ = writeln!(
        s,
        "- hnnc time: wall time of loading the networks and `engine::verify` for the block (the\n  \
         check of the spec file, a few ms, is not included). Cells: cell runs (every retry after\n  \
         a split counts) / splits."
    );
    let _ = writeln!(
        s,
        "- POLAR committed: the `Verification result` and `Running Time` (s) of the result file\n  \
         committed to POLAR_Tool (symbolic remainder on, hardware not stated;\n  \
         `results/polar_tool_committed_outputs.csv`). POLAR here: POLAR_Tool run on this\n  \
         machine kind (2 cores, whole process, median of 3; `results/polar_local_wall.csv`).\n  \
         POLAR ATVA: POLAR's time (s) in the POLAR paper's Table 1 (`results/polar_atva_table1.csv`).\n  \
         ReachNN*: verdict and time (s) of the ReachNN* README table (`results/reachnnstar_table1.csv`;\n  \
         ReachNN* uses different steps/targets on B2, B4, B5, see the spec comments). `-`: no published number.\n"
    );
    let _ = writeln!(
        s,
        "| benchmark | network | hnnc verdict | hnnc time (s) | cells / splits | POLAR committed | POLAR here (s) | POLAR ATVA (s) | ReachNN* |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {} / {} | {} | {} | {} | {} |",
            r.bench,
            r.net,
            r.verdict,
            r.time_s,
            r.cells,
            r.splits,
            peers.committed(&r.bench, &r.net),
            peers.local(&r.bench, &r.net),
            peers.atva(&r.bench, &r.net),
            peers.reachnn(&r.bench, &r.net),
        );
    }
    let _ = writeln!(
        s,
        "\n¹ `ARCH-COMP22/ACC/outputs/acc_50_1.txt`; POLAR's ARCH-COMP 2022 ACC network is a tanh\n\
         network with a 6-input affine preprocessing layer, not byte-identical to this file.\n\
         ² `ARCH-COMP22/Sherlock-B9`: `reachnn_benchmark_6__0.txt` (symbolic remainder off) /\n\
         `reachnn_benchmark_6__1.txt` (on; its verdict line is `XXXXXXX` as committed).\n"
    );
    let notes: Vec<&Row> = rows.iter().filter(|r| !r.note.is_empty()).collect();
    if !notes.is_empty() {
        let _ = writeln!(s, "## Why not SAFE\n");
        for r in notes {
            let _ = writeln!(s, "- {} {} (`{}`: {}): {} — {}", r.bench, r.net, r.file, r.block, r.verdict, r.note);
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "## VerticalCAS\n\n\
         `vertical_cas.hnn` expresses the advisory-switched planner with the hierarchical\n\
         construct: the previous advisory is a discrete state `adv` (`der adv = 0`), the behavior\n\
         layer is the list of the nine networks indexed by `adv` (`behavior [vcas_coc, ...][adv](...)\n\
         argmax {{ coc, ... }}`), and each mode (a new advisory) sets the acceleration with a\n\
         conditional on compliance and sets `adv` for the next step. The discrete update of the\n\
         benchmark is the exact solution of `der h = -hdot0; der hdot0 = acc; der tau = -1` with\n\
         `acc` held for 1 s. No POLAR figures are in the peers data; the NMAC band is checked at\n\
         every time (the benchmark checks at the steps).\n\n\
         ## Where hnnc is behind POLAR\n\n\
         Measured explanations are in `docs/performance.md`, section \"Peer benchmarks: where \
         hnnc is behind\".\n"
    );
    s
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let peers = root.join("..").join("shared").join("peers");
    if !peers.is_dir() {
        println!(
            "peers bench skipped: {} is missing (the ReachNN benchmark networks and the published \
             results are read in place from ../shared/peers and are not part of the repository)",
            peers.display()
        );
        return;
    }
    let filter = std::env::var("HNNC_PEERS_FILTER").ok();
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("specs").join("benchmarks"))
        .expect("specs/benchmarks")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("hnn"))
        .filter(|p| {
            filter.as_deref().is_none_or(|f| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.contains(f)))
        })
        .collect();
    // ReachNN 1-6 first, then the ARCH-COMP models.
    files.sort_by_key(|p| {
        let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
        (!n.starts_with("reachnn"), n)
    });
    let published = Peers::load(&peers);
    let out = root.join("docs").join("benchmarks.md");
    let mut rows = Vec::new();
    for f in &files {
        run_file(f, &mut rows);
        if filter.is_none() {
            std::fs::write(&out, render(&rows, &published, false)).expect("write docs/benchmarks.md");
        }
    }
    let doc = render(&rows, &published, true);
    if filter.is_none() {
        std::fs::write(&out, &doc).expect("write docs/benchmarks.md");
        println!("wrote {}", out.display());
    }
    println!("{doc}");
}
