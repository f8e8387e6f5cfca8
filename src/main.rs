//! The `hnnc` command line: argument parsing and dispatch only; the work is in the library.

use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use hnnc::driver::{self, Format, ProgressMode, TestFormat};
use hnnc::report::plot::Panels;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "hnnc", version, about = "Specify and verify neural-network planners")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Colours in diagnostics and progress bars: `auto` (on a terminal, unless NO_COLOR
    /// is set), `always` or `never`.
    #[arg(long, global = true, value_enum, default_value = "auto", value_name = "WHEN")]
    color: ColorArg,
    /// A folder of your own modules: `import "FILE"` looks there when FILE is not beside
    /// the importing file (repeatable; searched in order, before HNNC_PATH).
    #[arg(long = "lib-path", global = true, value_name = "DIR")]
    lib_path: Vec<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ColorArg {
    Auto,
    Always,
    Never,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Human,
    Json,
}

/// `--panels`: the verify figure's layout.
#[derive(Clone, Copy, ValueEnum)]
enum PanelsArg {
    /// One chart with every flowpipe box.
    None,
    /// One chart per mode of the planner, side by side.
    Modes,
}

impl From<PanelsArg> for Panels {
    fn from(p: PanelsArg) -> Panels {
        match p {
            PanelsArg::None => Panels::None,
            PanelsArg::Modes => Panels::Modes,
        }
    }
}

/// `--progress`: what `verify` shows while a block runs.
#[derive(Clone, Copy, ValueEnum)]
enum ProgressArg {
    Auto,
    Bar,
    Plain,
    None,
}

/// `hnnc test --format`.
#[derive(Clone, Copy, ValueEnum)]
enum TestFormatArg {
    Human,
    Junit,
    Json,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and check a spec; print its diagnostics (exit 2 on errors).
    Check {
        /// The spec; `-` reads standard input (imports resolve from the working directory).
        spec: PathBuf,
        /// `human` (default) or `json` for tools.
        #[arg(long, value_enum, default_value = "human")]
        format: FormatArg,
    },
    /// Compile every verify block into a reachability plan (JSON).
    Plan {
        /// The spec; `-` reads standard input.
        spec: PathBuf,
        /// Write the plan here instead of standard output (`-`: standard output).
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
        /// How diagnostics are printed.
        #[arg(long, value_enum, default_value = "human")]
        format: FormatArg,
    },
    /// Verify every verify block: SAFE, UNSAFE or UNKNOWN (exit 0, 1 or 3; 2 on errors).
    Verify {
        /// Spec files and folders (every .hnn inside, sorted); `-` reads standard input.
        #[arg(required = true)]
        specs: Vec<PathBuf>,
        /// Write the report (JSON, docs/report.md) here; `-` for standard output.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Only the verify blocks this names: a block's name, `PLANNER on SCENARIO`
        /// (`... #2`), a planner or a scenario.
        #[arg(long)]
        only: Option<String>,
        /// Worker threads (default: one per core), shared by blocks of different specs
        /// running in parallel; the answers do not depend on it.
        #[arg(long)]
        jobs: Option<usize>,
        /// Seconds per block before the analysis stops with UNKNOWN, or `none` (overrides
        /// `time limit`; default 300).
        #[arg(long = "time-limit", value_name = "S|none", value_parser = driver::parse_time_limit)]
        time_limit: Option<driver::TimeLimit>,
        /// `auto` (default): a bar on a terminal; `bar`; `plain`: a line every few
        /// seconds on standard error; `none`.
        #[arg(long, value_enum, default_value = "auto")]
        progress: ProgressArg,
        /// No progress display (`--progress none`).
        #[arg(long, short)]
        quiet: bool,
        /// Write one SVG figure per block, DIR/<planner>_on_<scenario>.svg.
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
        /// The figure's axes, two state names or `t` (time), like `t,x` (default: t and
        /// the first state).
        #[arg(long, value_name = "X,Y", requires = "plot")]
        axes: Option<String>,
        /// After a counterexample, still compute the reach sets (to the horizon or the time
        /// limit) for the report's flowpipe and the figure; the verdict stays UNSAFE.
        #[arg(long = "flowpipe-always")]
        flowpipe_always: bool,
        /// `modes`: one panel per mode side by side in each figure; `none` (default): one.
        #[arg(long, value_enum, default_value = "none", requires = "plot")]
        panels: PanelsArg,
        /// Verify only shard K (0-based) of N: every block's initial set is cut into
        /// top-level cells and cell i is shard i mod N's; `hnnc merge` combines the parts
        /// (docs/distributed.md). Needs --report.
        #[arg(long, value_name = "K/N", value_parser = driver::parse_shard)]
        shard: Option<driver::ShardArg>,
        /// Top-level cells per block of a sharded run (default: one per shard).
        #[arg(long = "shard-cells", value_name = "M", requires = "shard", value_parser = driver::parse_cells)]
        shard_cells: Option<usize>,
    },
    /// Combine the parts of a sharded run (`verify --shard K/N`) into one report; exit
    /// codes as verify (2 when the parts are not one run or a cell is missing).
    Merge {
        /// The parts' report files.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// Write the merged report here; `-` for standard output.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Merge the parts given even if some are missing: their cells are UNKNOWN.
        #[arg(long)]
        partial: bool,
        /// Write one SVG figure per block, as `verify --plot` does.
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
        /// The figure's axes, as for `verify`.
        #[arg(long, value_name = "X,Y", requires = "plot")]
        axes: Option<String>,
        /// One figure, or one panel per mode, as for `verify`.
        #[arg(long, value_enum, default_value = "none", requires = "plot")]
        panels: PanelsArg,
        /// Worker threads for sampling the figures' trajectories.
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Run every verify block of every .hnn under the paths (default `specs`) and compare
    /// with its `expect`; prints `N passed, N failed` (exit 0 only when all pass).
    Test {
        paths: Vec<PathBuf>,
        /// Worker threads (default: one per core), shared by blocks of different specs
        /// running in parallel; the answers do not depend on it.
        #[arg(long)]
        jobs: Option<usize>,
        /// Seconds per block before it stops with UNKNOWN, or `none` (overrides `time
        /// limit`; default 300).
        #[arg(long = "time-limit", value_name = "S|none", value_parser = driver::parse_time_limit)]
        time_limit: Option<driver::TimeLimit>,
        /// `human` (default): a line per block; `junit`: JUnit XML; `json`.
        #[arg(long, value_enum, default_value = "human")]
        format: TestFormatArg,
    },
    /// Fit the target planner's networks of every train item to its expert; write them.
    Train {
        spec: PathBuf,
        /// The training seed of every train item (instead of its `seed`): vary it without
        /// editing the spec.
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Sample trajectories of every verify block and check them (exit 1 on a violation).
    Simulate {
        spec: PathBuf,
        /// Trajectories per verify block (the initial box's corners and centre first).
        #[arg(long, default_value_t = 10_000)]
        samples: u64,
        /// Seed of the random samples (results do not depend on the thread count).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Only the verify block whose planner, scenario or `PLANNER on SCENARIO` matches.
        #[arg(long)]
        only: Option<String>,
        /// Write sampled trajectories (the first 100 per block) to this JSON file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write one density figure of the samples per block,
        /// DIR/<planner>_on_<scenario>_density.svg.
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
        /// The figure's axes, two state names or `t` (time), like `t,x` (default: t and
        /// the first state).
        #[arg(long, value_name = "X,Y", requires = "plot")]
        axes: Option<String>,
        /// Replay the counterexamples of this report (from `verify --report`) instead of
        /// sampling: their initial states, parameters and signals, exactly.
        #[arg(long, value_name = "REPORT", conflicts_with_all = ["plot", "out"])]
        replay: Option<PathBuf>,
    },
    /// Language server on standard input and output (for editors).
    Lsp,
    /// Show a network file's architecture, or its outputs at a point with `--eval`.
    Net {
        file: PathBuf,
        /// json, polar, reachnn or onnx (default: from the extension).
        #[arg(long)]
        format: Option<String>,
        /// For the ReachNN format: relu, tanh, sigmoid, linear, or hidden_output like relu_tanh.
        #[arg(long)]
        activation: Option<String>,
        /// Comma-separated input point, e.g. `--eval 0.8,0.5`.
        #[arg(long, allow_hyphen_values = true)]
        eval: Option<String>,
    },
    /// Print a shell completion script (e.g. `hnnc completions bash > /etc/bash_completion.d/hnnc`).
    Completions { shell: clap_complete::Shell },
    /// Print the man page (roff), e.g. `hnnc man > hnnc.1`.
    Man,
    /// Explain a diagnostic code, e.g. `hnnc explain E0101`.
    Explain { code: String },
}

fn format(f: FormatArg) -> Format {
    match f {
        FormatArg::Human => Format::Human,
        FormatArg::Json => Format::Json,
    }
}

fn main() -> ExitCode {
    driver::quiet_on_closed_output();
    let cli = Cli::parse();
    let colour = match cli.color {
        ColorArg::Auto => driver::Colour::Auto,
        ColorArg::Always => driver::Colour::Always,
        ColorArg::Never => driver::Colour::Never,
    };
    driver::configure(driver::Settings { colour, lib_path: cli.lib_path });
    match cli.command {
        Command::Check { spec, format: f } => driver::check(&spec, format(f)),
        Command::Plan { spec, output, format: f } => driver::plan(&spec, output.as_deref(), format(f)),
        Command::Simulate { spec, samples, seed, only, out, plot, axes, replay } => {
            driver::simulate(&spec, &driver::SimulateArgs { samples, seed, only, out, plot, axes, replay })
        }
        Command::Verify {
            specs,
            report,
            only,
            jobs,
            time_limit,
            progress,
            quiet,
            plot,
            axes,
            panels,
            flowpipe_always,
            shard,
            shard_cells,
        } => {
            let panels = panels.into();
            let progress = match (quiet, progress) {
                (true, _) | (_, ProgressArg::None) => ProgressMode::None,
                (_, ProgressArg::Auto) => ProgressMode::Auto,
                (_, ProgressArg::Bar) => ProgressMode::Bar,
                (_, ProgressArg::Plain) => ProgressMode::Plain,
            };
            let args = driver::VerifyArgs {
                report,
                only,
                jobs,
                time_limit,
                progress,
                plot,
                axes,
                panels,
                flowpipe_always,
                shard,
                shard_cells,
            };
            driver::verify(&specs, &args)
        }
        Command::Merge { parts, report, partial, plot, axes, panels, jobs } => {
            let args = driver::MergeArgs { report, partial, plot, axes, panels: panels.into(), jobs };
            driver::merge(&parts, &args)
        }
        Command::Test { paths, jobs, time_limit, format } => {
            let format = match format {
                TestFormatArg::Human => TestFormat::Human,
                TestFormatArg::Junit => TestFormat::Junit,
                TestFormatArg::Json => TestFormat::Json,
            };
            let args = driver::VerifyArgs { jobs, time_limit, progress: ProgressMode::None, ..Default::default() };
            driver::test(&paths, &args, format)
        }
        Command::Train { spec, seed } => hnnc::train::train_command(&spec, seed),
        Command::Lsp => driver::lsp(),
        Command::Net { file, format, activation, eval } => {
            driver::net(&file, format.as_deref(), activation.as_deref(), eval.as_deref())
        }
        Command::Completions { shell } => driver::completions(shell, Cli::command()),
        Command::Man => driver::man(Cli::command()),
        Command::Explain { code } => driver::explain(&code),
    }
}
