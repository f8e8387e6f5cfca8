//! `hnnc train SPEC`: fit the networks of a target planner to trajectories of an expert
//! planner (`docs/training.md`).
//!
//! For each `train` item of the root file: sample initial states (and parameters) from the
//! scenario, roll out the expert in plain `f64` (its period, the scenario's updates, the
//! expert's trigger, input saturation), collect per control step the target's network
//! inputs, the expert's mode and its saturated control, fit every network of the target
//! with Adam, and write hnnc JSON network files. Plain floating point: evidence, no proof.

pub mod mlp;
mod rollout;
mod target;

use crate::check::model::{Model, Train};
use crate::check::netfile::Activation;
use crate::check::{self, DiskFiles};
use crate::diag::{Code, render_terminal};
use mlp::{Data, Fit, Mlp, Rng};
use std::path::Path;
use std::process::ExitCode;

/// Exit code of a training failure (no data, unsupported target form, cannot write).
pub const EXIT_TRAIN_FAILURE: u8 = 1;

/// `hnnc train SPEC [--seed S]`: `seed` replaces every train item's `seed`.
pub fn train_command(spec: &Path, seed: Option<u64>) -> ExitCode {
    let files = bootstrap::Bootstrap::new();
    let checked = match bootstrap::check(spec, &files) {
        Some(c) => c,
        None => return ExitCode::from(crate::driver::EXIT_SPEC_ERRORS),
    };
    let trains: Vec<&Train> = checked.model.trains.iter().filter(|t| t.root).collect();
    if trains.is_empty() {
        eprintln!("error: `{}` has no `train` item", spec.display());
        return ExitCode::from(crate::driver::EXIT_SPEC_ERRORS);
    }
    let mut written: Vec<String> = Vec::new();
    for t in trains {
        let mut t = t.clone();
        t.seed = seed.unwrap_or(t.seed);
        match train_one(&checked.model, &t, &spec.display().to_string()) {
            Ok(mut w) => written.append(&mut w),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(EXIT_TRAIN_FAILURE);
            }
        }
    }
    for path in files.missing.borrow().iter() {
        if !written.iter().any(|w| Path::new(w) == path) {
            eprintln!("warning: `{}` does not exist and no train item wrote it", path.display());
        }
    }
    ExitCode::SUCCESS
}

/// Diagnostics printing and the stand-in networks that let a spec whose network files
/// do not exist yet be checked.
mod bootstrap {
    use super::*;
    use crate::check::{Checked, Files};
    use std::cell::RefCell;
    use std::collections::BTreeMap;
    use std::path::PathBuf;

    /// The disk, except that a missing `.json` network file reads as a stand-in of the
    /// shape given in `shapes` (inputs, outputs), 1 x 1 until learned from the checker.
    pub struct Bootstrap {
        pub shapes: RefCell<BTreeMap<PathBuf, (usize, usize)>>,
        pub missing: RefCell<Vec<PathBuf>>,
    }

    impl Bootstrap {
        pub fn new() -> Bootstrap {
            Bootstrap { shapes: RefCell::new(BTreeMap::new()), missing: RefCell::new(Vec::new()) }
        }
    }

    pub fn stand_in(inputs: usize, outputs: usize) -> String {
        let w: Vec<Vec<f64>> = vec![vec![0.0; inputs]; outputs];
        serde_json::json!({
            "format": "hnnc-network", "version": 1, "inputs": inputs,
            "layers": [{"weights": w, "bias": vec![0.0; outputs], "activation": "linear"}]
        })
        .to_string()
    }

    impl Files for Bootstrap {
        fn read(&self, path: &Path) -> std::io::Result<Vec<u8>> {
            match DiskFiles.read(path) {
                Ok(b) => Ok(b),
                Err(e) if path.extension().is_some_and(|x| x == "json") && e.kind() == std::io::ErrorKind::NotFound => {
                    let mut missing = self.missing.borrow_mut();
                    if !missing.iter().any(|p| p == path) {
                        missing.push(path.to_path_buf());
                    }
                    let (i, o) = self.shapes.borrow().get(path).copied().unwrap_or((1, 1));
                    Ok(stand_in(i, o).into_bytes())
                }
                Err(e) => Err(e),
            }
        }
    }

    /// The first number in `text` after `after`.
    fn number_after(text: &str, after: &str) -> Option<usize> {
        let rest = &text[text.find(after)? + after.len()..];
        let digits: String = rest.trim_start().chars().take_while(char::is_ascii_digit).collect();
        digits.parse().ok()
    }

    /// Checks the spec, learning the shapes of missing network files from the arity and
    /// output diagnostics; prints the diagnostics. `None` when the spec has errors.
    pub fn check(spec: &Path, files: &Bootstrap) -> Option<Checked> {
        let options = crate::driver::check_options();
        let mut checked = check::check_file(spec, files, &options);
        for _ in 0..8 {
            let missing = files.missing.borrow().clone();
            let mut changed = false;
            for d in &checked.diagnostics {
                if d.code == Code::ArgmaxCount
                    && let (Some(l), Some(k)) = (&d.primary, number_after(&d.message, "names"))
                {
                    let text = checked.sources.text(l.file).get(l.span.start..l.span.end).unwrap_or("");
                    for net in &checked.model.networks {
                        let path = PathBuf::from(&net.path);
                        if missing.contains(&path) && text.contains(net.name.as_str()) {
                            let mut shapes = files.shapes.borrow_mut();
                            let shape = shapes.entry(path).or_insert((1, 1));
                            if shape.1 != k {
                                shape.1 = k;
                                changed = true;
                            }
                        }
                    }
                    continue;
                }
                let Some(name) = d.message.strip_prefix("network `").and_then(|r| r.split('`').next()) else {
                    continue;
                };
                let Some(net) = checked.model.networks.iter().find(|n| n.name == name) else {
                    continue;
                };
                let path = PathBuf::from(&net.path);
                if !missing.contains(&path) {
                    continue;
                }
                let mut shapes = files.shapes.borrow_mut();
                let shape = shapes.entry(path).or_insert((1, 1));
                if d.code == Code::NetworkArity
                    && let Some(k) = number_after(&d.message, "is given")
                    && shape.0 != k
                {
                    shape.0 = k;
                    changed = true;
                }
                if d.code == Code::NetworkOutput {
                    let need = number_after(&d.message, "index").map_or(2, |i| i + 1);
                    if need > shape.1 {
                        shape.1 = need;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
            checked = check::check_file(spec, files, &options);
        }
        let colour = crate::driver::colour_stderr();
        let text = render_terminal(&checked.sources, &checked.diagnostics, colour);
        eprint!("{text}");
        if checked.has_errors() {
            let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
            eprintln!("error: {errors} error(s); nothing was trained");
            return None;
        }
        Some(checked)
    }
}

/// Epochs when the train item gives none: about two million sample visits, 20 to 500.
fn default_epochs(rows: usize) -> u64 {
    (2_000_000 / rows.max(1)).clamp(20, 500) as u64
}

/// Trains every network of one train item and writes the files.
fn train_one(model: &Model, t: &Train, spec: &str) -> Result<Vec<String>, String> {
    let tp = &model.planners[t.target];
    let ep = &model.planners[t.expert];
    let plan = target::analyse(model, tp)?;
    let scenarios: Vec<&crate::check::model::Scenario> = t.scenarios.iter().map(|s| &model.scenarios[*s]).collect();
    let samples = rollout::run(model, ep, &scenarios, t, &plan)?;
    let names: Vec<&str> = scenarios.iter().map(|s| s.name.as_str()).collect();
    eprintln!(
        "train {} from {} on {} (seed {}): {} trajectories, {} control steps",
        tp.name,
        ep.name,
        names.join(", "),
        t.seed,
        t.samples * scenarios.len() as u64,
        samples.steps
    );
    // Nothing is written unless every network has data.
    for (job, data) in plan.jobs.iter().zip(&samples.data) {
        if data.len() < 2 {
            return Err(format!(
                "no training data for network `{}` ({}): the expert never used its mode from this scenario's initial states",
                model.networks[job.net].name, job.role
            ));
        }
    }
    let mut written = Vec::new();
    for (k, job) in plan.jobs.iter().enumerate() {
        let data = &samples.data[k];
        let net = &model.networks[job.net];
        let line = fit_and_write(t, job, data, net, spec)?;
        println!("{line}");
        written.push(net.path.clone());
    }
    Ok(written)
}

/// Input normalisation: offsets and scales so the training inputs have mean 0, spread 1.
#[allow(clippy::disallowed_methods)]
fn normalisation(d: &Data, rows: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let n = d.x.first().map_or(0, Vec::len);
    let mut mean = vec![0.0; n];
    for &r in rows {
        mean.iter_mut().zip(&d.x[r]).for_each(|(m, x)| *m += x);
    }
    mean.iter_mut().for_each(|m| *m /= rows.len().max(1) as f64);
    let mut var = vec![0.0; n];
    for &r in rows {
        var.iter_mut().zip(d.x[r].iter().zip(&mean)).for_each(|(v, (x, m))| *v += (x - m) * (x - m));
    }
    let scale = var
        .iter()
        .map(|v| (v / rows.len().max(1) as f64).sqrt())
        .map(|s| if s > 1e-12 { 1.0 / s } else { 1.0 })
        .collect();
    (mean, scale)
}

/// Scale of the outputs so the targets fit inside a bounded output activation.
fn output_scale(act: Activation, d: &Data, rows: &[usize], o: usize) -> f64 {
    let max = rows.iter().filter(|&&r| d.mask[r][o]).map(|&r| d.y[r][o].abs()).fold(0.0, f64::max);
    match act {
        Activation::Tanh | Activation::Sigmoid if max > 0.95 => max / 0.9,
        _ => 1.0,
    }
}

fn fit_and_write(
    t: &Train,
    job: &target::Job,
    data: &Data,
    net: &crate::check::model::Network,
    spec: &str,
) -> Result<String, String> {
    let mut rng = Rng(mlp::splitmix_seed(t.seed, job.net as u64));
    let mut rows: Vec<usize> = (0..data.len()).collect();
    mlp::shuffle(&mut rows, &mut rng);
    let held = (rows.len() / 10).max(1);
    let (test, train) = rows.split_at(held);
    let (offset, scale) = normalisation(data, train);
    let outputs = job.outputs;
    let oscale: Vec<f64> = (0..outputs).map(|o| output_scale(t.output_activation, data, train, o)).collect();
    // The network is trained on normalised inputs and scaled targets.
    let mut nd = Data::default();
    for r in 0..data.len() {
        let x = data.x[r].iter().zip(offset.iter().zip(&scale)).map(|(x, (o, s))| (x - o) * s).collect();
        let y = data.y[r].iter().zip(&oscale).map(|(y, s)| y / s).collect();
        nd.push(x, y, data.mask[r].clone());
    }
    let mut sizes = vec![job.inputs];
    sizes.extend(&t.hidden);
    sizes.push(outputs);
    let mut mlp = Mlp::new(&sizes, t.hidden_activation, t.output_activation, &mut rng);
    let epochs = t.epochs.unwrap_or_else(|| default_epochs(train.len()));
    let every = (epochs / 20).max(1);
    eprintln!("  {} ({}): {} rows, {} held out, {} epochs", net.name, job.role, train.len(), test.len(), epochs);
    // A progress bar on a terminal (the loss lines go to standard error either way).
    let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
        let b = indicatif::ProgressBar::new(epochs);
        if let Ok(style) = indicatif::ProgressStyle::with_template(&crate::driver::progress_template(
            "    [{bar:30}] epoch {pos}/{len} {msg}",
        )) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    });
    mlp::fit(&mut mlp, &nd, train, Fit { epochs, batch: 64, lr: 3e-3 }, &mut rng, |e, loss| {
        if let Some(b) = &bar {
            b.set_position(e);
            b.set_message(format!("loss {loss:.6}"));
        }
        if e == 1 || e == epochs || e % every == 0 {
            let line = format!("    epoch {e}/{epochs}: training loss {loss:.6}");
            match &bar {
                Some(b) => b.println(line),
                None => eprintln!("{line}"),
            }
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // Held-out error in the planner's units (after the output scale).
    let held_mse = mlp::mse(&mlp, &nd, test);
    let rmse_units = held_mse_units(&mlp, &nd, test, &oscale);
    let mut line = format!("  {}: held-out RMSE {:.6}", net.name, rmse_units);
    if let Some(acc) = job.mode_accuracy(&mlp, &nd, test, &oscale) {
        line.push_str(&format!(", modes reproduced {:.1}%", 100.0 * acc));
    }
    eprintln!("{line} (normalised MSE {held_mse:.6})");
    let text = network_json(&mlp, &offset, &scale, &oscale, t, job, spec, net);
    let path = Path::new(&net.path);
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| format!("cannot create `{}`: {e}", parent.display()))?;
    }
    std::fs::write(path, text + "\n").map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
    Ok(format!("wrote {} (network `{}`, {} -> {:?} -> {})", net.path, net.name, job.inputs, t.hidden, outputs))
}

#[allow(clippy::disallowed_methods)]
fn held_mse_units(net: &Mlp, d: &Data, rows: &[usize], oscale: &[f64]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for &r in rows {
        let out = net.forward(&d.x[r]);
        for (o, (y, (t, m))) in out.iter().zip(d.y[r].iter().zip(&d.mask[r])).enumerate() {
            if *m {
                let e = (y - t) * oscale[o];
                sum += e * e;
                n += 1;
            }
        }
    }
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
}

#[allow(clippy::too_many_arguments)]
fn network_json(
    mlp: &Mlp,
    offset: &[f64],
    scale: &[f64],
    oscale: &[f64],
    t: &Train,
    job: &target::Job,
    spec: &str,
    net: &crate::check::model::Network,
) -> String {
    let layers: Vec<serde_json::Value> = mlp
        .layers
        .iter()
        .map(|l| {
            let rows: Vec<Vec<f64>> = l.weights.chunks(l.cols.max(1)).map(<[f64]>::to_vec).collect();
            serde_json::json!({"weights": rows, "bias": l.bias, "activation": l.activation})
        })
        .collect();
    let doc = serde_json::json!({
        "format": "hnnc-network",
        "version": 1,
        "inputs": job.inputs,
        "layers": layers,
        "input_offset": offset,
        "input_scale": scale,
        "output_offset": vec![0.0; oscale.len()],
        "output_scale": oscale,
        "meta": {
            "generator": "hnnc train",
            "network": net.name,
            "role": job.role,
            "spec": spec,
            "seed": t.seed,
            "samples": t.samples,
            "epochs": t.epochs,
            "hidden": t.hidden,
        }
    });
    serde_json::to_string_pretty(&doc).unwrap_or_default()
}
