//! What `verify` and `test` show while a block runs (`--progress`): a bar per running
//! block on a terminal, or a line every few seconds for logs. Read from the engine's
//! live counters ([`Progress`]); nothing here changes an answer.

use crate::engine::Progress;
use crate::plan::ReachPlan;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `--progress`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ProgressMode {
    /// A bar when standard error is a terminal, nothing otherwise.
    #[default]
    Auto,
    Bar,
    /// A line on standard error every [`PLAIN_EVERY`].
    Plain,
    None,
}

/// Blocks shorter than this show no bar.
const BAR_AFTER: Duration = Duration::from_secs(1);
/// How often `--progress plain` prints a line.
pub const PLAIN_EVERY: Duration = Duration::from_secs(5);

/// Shared by every block of a run, so that parallel blocks get one bar each.
pub struct Display {
    mode: ProgressMode,
    multi: indicatif::MultiProgress,
}

impl Display {
    pub fn new(mode: ProgressMode) -> Display {
        let mode = match mode {
            ProgressMode::Auto if std::io::stderr().is_terminal() => ProgressMode::Bar,
            ProgressMode::Auto => ProgressMode::None,
            m => m,
        };
        Display { mode, multi: indicatif::MultiProgress::new() }
    }

    pub fn shows(&self) -> bool {
        self.mode != ProgressMode::None
    }

    /// Shows `p` for the block `plan` until `done` is set (run on its own thread).
    pub fn follow(&self, plan: &ReachPlan, p: &Progress, done: &AtomicBool) {
        let start = Instant::now();
        let name = super::verify::display_name(plan);
        let steps = plan.setup.horizon_steps;
        let mut bar: Option<indicatif::ProgressBar> = None;
        let mut next_line = PLAIN_EVERY;
        while !done.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(50));
            let elapsed = start.elapsed();
            match self.mode {
                ProgressMode::Bar => {
                    if bar.is_none() && elapsed > BAR_AFTER {
                        bar = Some(self.new_bar(&name, steps));
                    }
                    if let Some(b) = &bar {
                        b.set_position(p.step.load(Ordering::Relaxed) as u64);
                        b.set_message(counts(p, steps, elapsed));
                    }
                }
                ProgressMode::Plain if elapsed >= next_line => {
                    let step = p.step.load(Ordering::Relaxed);
                    eprintln!(
                        "progress: {name}: step {step}/{steps}, {}, {:.0} s elapsed",
                        counts(p, steps, elapsed),
                        elapsed.as_secs_f64()
                    );
                    next_line += PLAIN_EVERY;
                }
                _ => {}
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
            self.multi.remove(&b);
        }
    }

    fn new_bar(&self, name: &str, steps: usize) -> indicatif::ProgressBar {
        let b = self.multi.add(indicatif::ProgressBar::new(steps as u64));
        if let Ok(style) = indicatif::ProgressStyle::with_template(&super::progress_template(
            "{prefix} [{bar:30}] step {pos}/{len} {msg} ({elapsed})",
        )) {
            b.set_style(style.progress_chars("=> "));
        }
        b.set_prefix(name.to_string());
        b
    }
}

/// `120 cells done, 16 pending, 7 splits, ~40 s left`: the estimate extrapolates the
/// steps reached so far (none before the first re-gridding).
fn counts(p: &Progress, steps: usize, elapsed: Duration) -> String {
    let (done, pending, splits) =
        (p.cells.load(Ordering::Relaxed), p.pending.load(Ordering::Relaxed), p.splits.load(Ordering::Relaxed));
    let step = p.step.load(Ordering::Relaxed);
    let left = if step > 0 && step < steps {
        let s = elapsed.as_secs_f64() * (steps - step) as f64 / step as f64;
        format!(", ~{s:.0} s left")
    } else {
        String::new()
    };
    format!("{done} cells done, {pending} pending, {splits} splits{left}")
}
