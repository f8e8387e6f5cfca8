//! Tests of the simulator against closed forms and hand-computed closed loops.
#![allow(clippy::disallowed_methods)]
// Lane loops index several structure-of-arrays registers by the same lane on purpose.
#![allow(clippy::needless_range_loop)]

use super::*;
use crate::plan::ReachPlan;
use std::path::PathBuf;

/// A JSON network: layers of `(weights, bias, activation)`.
fn net(inputs: usize, layers: &[(&str, &str, &str)]) -> String {
    let layers: Vec<String> =
        layers.iter().map(|(w, b, a)| format!(r#"{{"weights": {w}, "bias": {b}, "activation": "{a}"}}"#)).collect();
    format!(r#"{{"format": "hnnc-network", "version": 1, "inputs": {inputs}, "layers": [{}]}}"#, layers.join(", "))
}

/// A network whose single output is the constant `c` whatever its inputs.
fn constant_net(inputs: usize, c: f64) -> String {
    let zeros = format!("[[{}]]", vec!["0.0"; inputs].join(", "));
    net(inputs, &[(&zeros, &format!("[{c:?}]"), "linear")])
}

/// Writes the spec and networks into a fresh folder; returns every plan of the spec.
fn plans(name: &str, spec: &str, nets: &[(&str, String)]) -> (PathBuf, Vec<ReachPlan>) {
    let dir = std::env::temp_dir().join(format!("hnnc-sim-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (p, text) in nets {
        std::fs::write(dir.join(p), text).unwrap();
    }
    let path = dir.join("spec.hnn");
    std::fs::write(&path, spec).unwrap();
    let checked = crate::check::check_file(&path, &crate::check::DiskFiles, &crate::check::Options::from_env());
    if checked.has_errors() {
        panic!("{}", crate::diag::render_terminal(&checked.sources, &checked.diagnostics, false));
    }
    let file = crate::plan::build(&checked.model, &checked.sources, &path.display().to_string());
    (path, file.plans)
}

/// `hnnc simulate` (now in the driver) with the arguments the tests use.
fn simulate_command(
    spec: &std::path::Path,
    samples: u64,
    seed: u64,
    only: Option<&str>,
    out: Option<&std::path::Path>,
) -> std::process::ExitCode {
    let args = crate::driver::SimulateArgs {
        samples,
        seed,
        only: only.map(String::from),
        out: out.map(std::path::Path::to_path_buf),
        ..Default::default()
    };
    crate::driver::simulate(spec, &args)
}

fn compile(plan: &ReachPlan) -> Loop {
    let nets = load_networks(plan).unwrap();
    Loop::new(plan, &nets).unwrap()
}

fn one(name: &str, spec: &str, nets: &[(&str, String)]) -> Loop {
    let (_, p) = plans(name, spec, nets);
    compile(&p[0])
}

const DOUBLE_INTEGRATOR: &str = "
system DI { state x; state v; input u in [-5, 3]; der x = v; der v = u }
network k = \"k.json\"
planner P for DI { every 0.5 s; u = k(x, v) }
scenario S for DI { initial { x in [0, 1]; v in [-1, 1] } horizon 3 s }
verify P on S {}
";

#[test]
fn constant_network_matches_the_closed_form() {
    // u = 0.5 (zero weights, bias 0.5): x = x0 + v0 t + t^2 / 4, v = v0 + t / 2.
    let lp = one("closed_form", DOUBLE_INTEGRATOR, &[("k.json", constant_net(2, 0.5))]);
    assert_eq!(lp.poly_degree(), Some(2));
    let stats = sample_block(&lp, 300, 7, 300);
    assert_eq!(stats.kept.len(), 300);
    let mut checked = 0;
    for s in &stats.kept {
        let (x0, v0) = (s.start[0], s.start[1]);
        assert_eq!(s.record.times.len(), 7, "6 steps and the end");
        for (t, x) in s.record.times.iter().zip(&s.record.states) {
            assert!((x[0] - (x0 + v0 * t + t * t / 4.0)).abs() < 1e-12, "x at {t}: {x:?}");
            assert!((x[1] - (v0 + t / 2.0)).abs() < 1e-12, "v at {t}: {x:?}");
            checked += 1;
        }
    }
    assert_eq!(checked, 2100);
    // Saturation: a constant 10 is held at the bound 3.
    let lp = one("saturated", DOUBLE_INTEGRATOR, &[("k.json", constant_net(2, 10.0))]);
    let (rec, _) = replay(&lp, &[0.0, 0.0]);
    let (t, x) = (rec.times[6], &rec.states[6]);
    assert_eq!(t, 3.0);
    assert!((x[0] - 1.5 * t * t).abs() < 1e-12 && (x[1] - 3.0 * t).abs() < 1e-12, "{x:?}");
}

#[test]
fn rk4_matches_the_closed_form_of_a_non_polynomial_flow() {
    // w' = -w is not nilpotent: RK4 with 20 sub-steps per period.
    let spec = "
system D { state x; state w; input u; der x = u; der w = -w }
network k = \"k.json\"
planner P for D { every 0.5 s; u = k(x, w) }
scenario S for D { initial { x in [0, 1]; w in [1, 2] } horizon 3 s }
verify P on S {}
";
    let lp = one("rk4", spec, &[("k.json", constant_net(2, -0.25))]);
    assert_eq!(lp.poly_degree(), None);
    let stats = sample_block(&lp, 100, 1, 100);
    for s in &stats.kept {
        for (t, x) in s.record.times.iter().zip(&s.record.states) {
            assert!((x[0] - (s.start[0] - 0.25 * t)).abs() < 1e-12);
            let w = s.start[1] * (-t).exp();
            assert!((x[1] - w).abs() < 1e-8 * w, "w at {t}: {} vs {w}", x[1]);
            // Exactly RK4's amplification factor per sub-step, 1 - h + h^2/2 - h^3/6 + h^4/24.
            let h = 0.5 / DEFAULT_SUBSTEPS as f64;
            let r: f64 = 1.0 - h + h * h / 2.0 - h * h * h / 6.0 + h * h * h * h / 24.0;
            let n = (t / h).round() as i32;
            let rk = s.start[1] * r.powi(n);
            assert!((x[1] - rk).abs() < 1e-13 * rk, "w at {t}: {} vs {rk}", x[1]);
        }
    }
}

fn band_spec(flow_w: &str, band: &str) -> String {
    format!(
        "
system D {{ state x; state v; state w; input u; der x = v; der v = u; der w = {flow_w} }}
network k = \"k.json\"
planner P for D {{ every 1 s; u = k(x, v) }}
scenario S for D {{ initial {{ x in [0, 0.01]; v = 1; w = 1 }} unsafe band {{ {band} }} horizon 5 s }}
verify P on S {{}}
"
    )
}

#[test]
fn a_band_crossed_between_control_steps_is_found() {
    let nets = [("k.json", constant_net(2, 0.0))];
    // x = x0 + t: the band is crossed during step 2 (t in [2.4, 2.45]), never at a step.
    // `0.1 * x` has an interval coefficient (0.1 is not a binary number): outer reading.
    for (name, flow, band) in [
        ("band_poly", "0", "2.4 <= x; x <= 2.45"),
        ("band_poly_interval", "0", "0.24 <= 0.1 * x; 0.1 * x <= 0.245"),
        ("band_rk4", "-w", "2.4 <= x; x <= 2.46"),
    ] {
        let lp = one(name, &band_spec(flow, band), &nets);
        assert_eq!(lp.poly_degree().is_some(), flow == "0", "{name}");
        let stats = sample_block(&lp, 200, 3, 0);
        assert_eq!(stats.violations, 200, "{name}: every trajectory crosses");
        let f = stats.first.unwrap();
        let x0 = f.start[0];
        let at = f.violation.at;
        assert!(at > 2.0 && at < 3.0, "{name}: at {at}");
        assert!(x0 + at >= 2.4 - 1e-12 && x0 + at <= 2.46 + 1e-12, "{name}: x0 {x0} at {at}");
        assert_eq!(f.violation.kind, Kind::Unsafe(0));
        // The control steps alone never see it.
        for k in 0..=5 {
            assert!(!(2.4..=2.46).contains(&(x0 + k as f64)));
        }
    }
    for (name, flow) in [("never_poly", "0"), ("never_rk4", "-w")] {
        let lp = one(name, &band_spec(flow, "5.4 <= x; x <= 5.45"), &nets);
        assert_eq!(sample_block(&lp, 200, 3, 0).violations, 0, "{name}: the band is beyond the horizon");
    }
}

#[test]
fn sampling_is_deterministic_across_thread_counts() {
    let spec = "
system D { state x; state v; input u in [-2, 2]; param k in [0.5, 1.5]; der x = v; der v = k * u - 0.1 * v * v }
network n = \"n.json\"
planner P for D { every 0.2 s; u = 2 * n(x, v) }
scenario S for D { initial { x in [-1, 1]; v in [-1, 1] } unsafe hit { x >= 1.2 } horizon 4 s }
verify P on S {}
";
    let n = net(
        2,
        &[
            ("[[0.7, -0.3], [-0.5, 0.9], [0.2, 0.4]]", "[0.1, -0.2, 0.05]", "relu"),
            ("[[-0.8, 0.6, -0.4]]", "[0.02]", "tanh"),
        ],
    );
    let lp = one("determinism", spec, &[("n.json", n)]);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| sample_block(&lp, 5000, 42, 150))
    };
    let (a, b) = (run(1), run(2));
    assert!(a.violations > 0 && a.violations < 5000, "{}", a.violations);
    assert_eq!(a, b);
    let bits = |s: &BlockStats| -> Vec<u64> {
        s.kept.iter().flat_map(|k| k.record.states.iter().flatten().map(|v| v.to_bits())).collect()
    };
    assert_eq!(bits(&a), bits(&b));
    // One trajectory alone gives the same bits as inside a batch.
    for k in &a.kept {
        let (rec, v) = replay(&lp, &k.start);
        assert_eq!(rec, k.record);
        assert_eq!(v, k.violation);
    }
    // A different seed gives different samples after the corners and the centre.
    let c = sample_block(&lp, 5000, 43, 150);
    assert_eq!(
        a.kept[..5].iter().map(|k| &k.start).collect::<Vec<_>>(),
        c.kept[..5].iter().map(|k| &k.start).collect::<Vec<_>>()
    );
    assert_ne!(a.kept[40].start, c.kept[40].start);
}

#[test]
fn the_batch_network_gives_the_bits_of_the_main_crate() {
    let text =
        net(3, &[("[[0.7, -0.3, 0.1], [-0.5, 0.9, 0.3]]", "[0.1, -0.2]", "relu"), ("[[-0.8, 0.6]]", "[0.02]", "tanh")]);
    let file =
        crate::check::netfile::read_network(text.as_bytes(), crate::check::netfile::NetFormat::Json, None).unwrap();
    let n = crate::nn::Network::from(&file);
    let b = prog::BatchNet::new(&n);
    let mut regs = vec![[0.0; LANES]; 4];
    for l in 0..LANES {
        for j in 0..3 {
            regs[j][l] = ((l * 3 + j) as f64 * 0.618_033_988_75).fract() * 4.0 - 2.0;
        }
    }
    b.eval_lanes(&mut regs, &[0, 1, 2], 3, &mut Default::default());
    for l in 0..LANES {
        let y = n.eval(&[regs[0][l], regs[1][l], regs[2][l]]);
        assert_eq!(y[0].to_bits(), regs[3][l].to_bits());
    }
}

const BOX: &str = "
system B { state x; state y; input u; der x = u; der y = 0 }
network k = \"k.json\"
planner P for B { every 1 s; u = k(x, y) }
";

#[test]
fn a_violation_is_reported_where_the_trajectory_enters() {
    // x = x0 + t: from x0 = 0 the band [0.3, 0.9] is entered at t = 0.3 exactly (its
    // midpoint, 0.6, was reported before), and left at 0.9.
    let spec = format!(
        "{BOX}
scenario Band for B {{ initial {{ x = 0; y = 0 }} unsafe band {{ 0.3 <= x <= 0.9 }} horizon 1 s }}
verify P on Band {{}}
"
    );
    let (_, ps) = plans("entry", &spec, &[("k.json", constant_net(2, 1.0))]);
    let lp = compile(&ps[0]);
    let (_, v) = replay(&lp, &[0.0, 0.0]);
    let v = v.expect("the band is entered");
    // Reported 2^-20 of the rest of the interval (0.6) past the entry: inside the set by
    // more than rounding, and the entry to within a microsecond.
    assert!(v.at > 0.3 + 1e-9 && v.at <= 0.3 + 1e-6, "entered at {}, not just after 0.3", v.at);
    assert!(v.state[0] > 0.3 + 1e-9 && v.state[0] <= 0.3 + 1e-6, "{:?}", v.state);
}

#[test]
fn the_falsifier_finds_a_one_percent_region_and_nothing_in_a_safe_box() {
    // x = x0 + t over 1 s, so the x band is met from x0 >= 0.2; the y band is 1/80 of the
    // box: the violating initial states are 1% of [0, 1]^2, away from corners and centre.
    let spec = format!(
        "{BOX}
scenario Bad for B {{ initial {{ x in [0, 1]; y in [0, 1] }} unsafe spot {{ 1.2 <= x <= 1.21; 0.6 <= y <= 0.6125 }} horizon 1 s }}
scenario Good for B {{ initial {{ x in [0, 1]; y in [0, 1] }} unsafe spot {{ 1.2 <= x <= 1.21; 1.6 <= y <= 1.7 }} horizon 1 s }}
verify P on Bad {{}}
verify P on Good {{}}
"
    );
    let (_, ps) = plans("falsify", &spec, &[("k.json", constant_net(2, 1.0))]);
    let nets = load_networks(&ps[0]).unwrap();
    // Exact fraction by sampling.
    let lp = compile(&ps[0]);
    let frac = sample_block(&lp, 200_000, 5, 0).violations as f64 / 200_000.0;
    assert!((frac - 0.01).abs() < 0.001, "{frac}");
    let cell = [[0.0, 1.0], [0.0, 1.0]];
    // With 12 samples, sampling alone (no local search) misses it for this seed...
    let budget = Budget { samples: 12, starts: 3, local_steps: 0, seed: 9, deadline: None, stop: None };
    assert_eq!(falsify(&ps[0], &nets, &cell, budget), None);
    // ... and the local search finds it.
    let budget = Budget { samples: 12, starts: 3, local_steps: 60, seed: 9, deadline: None, stop: None };
    let c = falsify(&ps[0], &nets, &cell, budget).expect("a counterexample");
    assert_eq!(c.unsafe_set, "spot");
    assert!((0.6..=0.6125).contains(&c.initial[1]) && c.initial[0] >= 0.2 - 1e-9, "{:?}", c.initial);
    assert!((1.2..=1.21).contains(&(c.initial[0] + c.at)), "{c:?}");
    assert_eq!(c.times.last(), Some(&c.at));
    assert_eq!(c.times[0], 0.0);
    assert_eq!(c.states[0], c.initial);
    // Plain re-simulation agrees.
    assert!(replay(&lp, &c.initial).1.is_some());
    let json = serde_json::to_value(&c).unwrap();
    assert!(json.get("unsafe").is_some() && json.get("at").is_some() && json.get("params").is_none());
    // The safe scenario: nothing, even with a large budget.
    let safe = Budget { samples: 2000, starts: 8, local_steps: 60, seed: 9, deadline: None, stop: None };
    assert_eq!(falsify(&ps[1], &nets, &cell, safe), None);
}

/// x' = u, s' = 0 and a clock; the behavior network reads s; mode `down` drives u = -1,
/// `up` drives u = +1.
fn modes_spec(behavior: &str, trigger: &str) -> String {
    format!(
        "
system M {{ state x; state s; state t; input u; der x = u; der s = 0; der t = 1 }}
network mu = \"mu.json\"
network mu2 = \"mu2.json\"
network kd = \"kd.json\"
network ku = \"ku.json\"
planner H for M {{
    every 0.5 s
    {behavior}
    {trigger}
    mode down {{ u = kd(x, s) }}
    mode up {{ u = ku(x, s) }}
}}
scenario Fixed for M {{ initial {{ x = 0; s in [-1, 1]; t = 0 }} horizon 3 s }}
scenario Switch for M {{ initial {{ x = 0; s = -1; t = 0 }} at t = 1 {{ s = 1 }} horizon 3 s }}
verify H on Fixed {{}}
verify H on Switch {{}}
"
    )
}

fn modes_nets() -> Vec<(&'static str, String)> {
    vec![
        ("mu.json", net(1, &[("[[1.0]]", "[0.0]", "linear")])),
        ("mu2.json", net(1, &[("[[-1.0], [1.0]]", "[0.0, 0.0]", "linear")])),
        ("kd.json", constant_net(2, -1.0)),
        ("ku.json", constant_net(2, 1.0)),
    ]
}

#[test]
fn modes_by_rules_and_argmax() {
    for (name, behavior) in [
        ("rules", "behavior mu(s) { down if mu < 0; up otherwise }"),
        ("argmax", "behavior mu2(s) argmax { down, up }"),
    ] {
        let (_, ps) = plans(name, &modes_spec(behavior, "trigger once"), &modes_nets());
        let lp = compile(&ps[0]);
        assert_eq!(lp.mode_names, ["down", "up"]);
        let stats = sample_block(&lp, 1000, 2, 1000);
        // The corners s = -1 and s = 1, then the centre s = 0 (`up`: mu < 0 fails; argmax tie -> first).
        let centre_up = name == "rules";
        for k in &stats.kept {
            let s = k.start[1];
            let up = s > 0.0 || (s == 0.0 && centre_up);
            let x_end = k.record.states.last().unwrap()[0];
            assert_eq!(x_end, if up { 3.0 } else { -3.0 }, "{name}: s = {s}");
            assert!(k.record.modes.iter().all(|m| *m == usize::from(up)));
        }
        let ups = stats.kept.iter().filter(|k| k.start[1] > 0.0 || (k.start[1] == 0.0 && centre_up)).count() as u64;
        assert_eq!(stats.modes, vec![1000 - ups, ups], "{name}");
    }
}

#[test]
fn triggers_and_updates() {
    let behavior = "behavior mu(s) { down if mu < 0; up otherwise }";
    // Switch: s = -1 until the update at t = 1 (step 2) sets s = 1.
    for (trigger, modes) in [
        ("trigger once", [0, 0, 0, 0, 0, 0]),
        ("trigger on update", [0, 0, 1, 1, 1, 1]),
        ("trigger every 1.5 s", [0, 0, 0, 1, 1, 1]),
        ("", [0, 0, 1, 1, 1, 1]),
    ] {
        let (_, ps) = plans("trigger", &modes_spec(behavior, trigger), &modes_nets());
        let lp = compile(&ps[1]);
        let stats = sample_block(&lp, 1, 0, 1);
        let r = &stats.kept[0].record;
        assert_eq!(r.modes, modes, "{trigger}");
        assert_eq!(r.times, [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]);
        let s: Vec<f64> = r.states.iter().map(|x| x[1]).collect();
        assert_eq!(s, [-1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0], "the update is applied at step 2");
        let x_end: f64 = modes.iter().map(|m| if *m == 1 { 0.5 } else { -0.5 }).sum();
        assert_eq!(r.states[6][0], x_end, "{trigger}");
    }
}

#[test]
fn goals_remove_trajectories_and_reach_obligations_are_checked_at_their_step() {
    let run = |name: &str, sets: &str| {
        let spec = format!(
            "
system G {{ state x; input u; der x = u }}
network k = \"k.json\"
planner P for G {{ every 0.5 s; u = k(x) }}
scenario S for G {{ initial {{ x in [0, 0.2] }} {sets} horizon 3 s }}
verify P on S {{}}
"
        );
        let lp = one(name, &spec, &[("k.json", constant_net(1, 1.0))]);
        sample_block(&lp, 500, 4, 500)
    };
    // x = x0 + t: the unsafe set x >= 2.3 is met at t >= 2.1, after the goal x >= 1.4
    // took every trajectory out (at step 3, t = 1.5, x >= 1.5).
    let s = run("goal_off", "unsafe far { x >= 2.3 }");
    assert_eq!(s.violations, 500);
    let s = run("goal_on", "unsafe far { x >= 2.3 } goal near { x >= 1.4 }");
    assert_eq!((s.violations, s.goals), (0, 500));
    assert!(s.kept.iter().all(|k| k.record.times.last() == Some(&1.5)));
    // Reach at 2 s (step 4): x0 + 2 >= 2.1 fails for x0 < 0.1.
    let s = run("reach_ok", "reach r { x >= 2.0 } at 2 s");
    assert_eq!(s.violations, 0);
    let s = run("reach_bad", "reach r { x >= 2.1 } at 2 s");
    let expected = s.kept.iter().filter(|k| k.start[0] + 2.0 < 2.1).count() as u64;
    assert!(expected > 100 && s.violations == expected, "{} vs {expected}", s.violations);
    let f = s.first.unwrap();
    assert_eq!((f.violation.kind, f.violation.at), (Kind::Reach(0), 2.0));
}

#[test]
fn the_simulate_command_exit_codes_and_trajectory_file() {
    use std::process::ExitCode;
    let spec = format!(
        "{BOX}
scenario Bad for B {{ initial {{ x in [0, 1]; y in [0, 1] }} unsafe edge {{ x >= 1.5 }} horizon 1 s }}
scenario Good for B {{ initial {{ x in [0, 1]; y in [0, 1] }} unsafe edge {{ x >= 2.5 }} horizon 1 s }}
verify P on Bad {{}}
verify P on Good {{}}
"
    );
    let (path, _) = plans("command", &spec, &[("k.json", constant_net(2, 1.0))]);
    let out = path.with_file_name("traj.json");
    assert_eq!(simulate_command(&path, 1000, 1, None, Some(&out)), ExitCode::from(1));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["format"], "hnnc-trajectories");
    assert_eq!(v["version"], 1);
    let blocks = v["blocks"].as_array().unwrap();
    assert_eq!(blocks.len(), 2);
    assert_eq!(blocks[0]["states"], serde_json::json!(["x", "y"]));
    let trajs = blocks[0]["trajectories"].as_array().unwrap();
    assert_eq!(trajs.len(), MAX_WRITTEN);
    let bad = trajs.iter().find(|t| !t["violation"].is_null()).unwrap();
    assert_eq!(bad["violation"]["set"], "edge");
    assert!(blocks[1]["trajectories"].as_array().unwrap().iter().all(|t| t["violation"].is_null()));
    assert_eq!(simulate_command(&path, 1000, 1, Some("Good"), None), ExitCode::SUCCESS);
    assert_eq!(simulate_command(&path, 1000, 1, Some("P on Bad"), None), ExitCode::from(1));
    assert_eq!(simulate_command(&path, 1000, 1, Some("Nothing"), None), ExitCode::from(2));
    let broken = path.with_file_name("broken.hnn");
    std::fs::write(&broken, "system { oops").unwrap();
    assert_eq!(simulate_command(&broken, 10, 1, None, None), ExitCode::from(2));
}

/// `x' = -1000 x + u` (u = 0) with a period of 0.1 s: RK4 at the first try's 20 sub-steps
/// (h L = 5) is unstable and would leave [0, 1] at once.
const STIFF: &str = "
system S { state x; input u; der x = -1000 * x + u }
network k = \"k.json\"
planner P for S { every 0.1 s; u = k(x) }
scenario Sc for S { initial { x in [0.9, 1] } unsafe high { x >= 2 } horizon 1 s }
verify P on Sc {}
";

#[test]
fn a_stiff_plant_is_followed_not_blown_up() {
    let (_, ps) = plans("stiff", STIFF, &[("k.json", constant_net(1, 0.0))]);
    let lp = compile(&ps[0]);
    assert_eq!(lp.poly_degree(), None);
    let stats = sample_block(&lp, 10_000, 3, 200);
    assert_eq!((stats.samples, stats.violations, stats.diverged), (10_000, 0, 0), "{:?}", stats.first);
    // The step-size control took more sub-steps than the first try (h L <= 0.1 needs 1000).
    assert_eq!(stats.steps.periods, 10 * 10_000);
    assert!(stats.steps.most >= 1000 && stats.steps.most <= MAX_SUBSTEPS as u64, "{:?}", stats.steps);
    assert!(lp.integration_used(&stats.steps).contains("taken: "), "{}", lp.integration_used(&stats.steps));
    assert_eq!(stats.kept.len(), 200);
    for s in &stats.kept {
        let x0 = s.start[0];
        assert_eq!(s.record.times.len(), 11);
        let xs: Vec<f64> = s.record.states.iter().map(|x| x[0]).collect();
        assert!(xs.iter().all(|x| (0.0..=1.0).contains(x)), "x0 {x0}: {xs:?}");
        // (Below the smallest normal number the tolerance is absolute: no order there.)
        assert!(xs.windows(2).all(|w| w[1] <= w[0] || w[0] < f64::MIN_POSITIVE), "x0 {x0} does not decay: {xs:?}");
        // Faithful: x0 e^{-1000 t} to 1e-3 while it is a normal number.
        for (t, x) in s.record.times.iter().zip(&xs).take(6) {
            let exact = x0 * (-1000.0 * t).exp();
            assert!((x - exact).abs() <= 1e-3 * exact, "x0 {x0} at {t}: {x} vs {exact}");
        }
        assert!(xs[10] < 1e-200, "{xs:?}");
    }
    let nets = load_networks(&ps[0]).unwrap();
    let budget = Budget { samples: 512, starts: 4, local_steps: 20, seed: 1, deadline: None, stop: None };
    assert_eq!(falsify(&ps[0], &nets, &[[0.9, 1.0]], budget), None);
}

/// `x' = x^2` from x0 blows up at t = 1 / x0; the clock `t` meets `late` only after that.
const EXPLODING: &str = "
system E { state x; state t; input u; der x = x^2; der t = 1 }
network k = \"k.json\"
planner P for E { every 1 s; u = k(x, t) }
scenario One for E { initial { x = 1; t = 0 } unsafe late { t >= 2.5 } horizon 3 s }
scenario Range for E { initial { x in [0.5, 1]; t = 0 } unsafe late { t >= 2.5 } horizon 3 s }
verify P on One {}
verify P on Range {}
";

/// Every number of a JSON document is finite (serde writes NaN and infinities as `null`),
/// and `null` appears only as the value of `violation` or `diverged`.
fn assert_no_null(v: &serde_json::Value, key: &str) {
    match v {
        serde_json::Value::Null => assert!(key == "violation" || key == "diverged", "null at `{key}`"),
        serde_json::Value::Array(a) => a.iter().for_each(|x| assert_no_null(x, key)),
        serde_json::Value::Object(o) => o.iter().for_each(|(k, x)| assert_no_null(x, k)),
        serde_json::Value::Number(n) => assert!(n.as_f64().is_some_and(f64::is_finite), "{n} at `{key}`"),
        _ => {}
    }
}

#[test]
fn an_exploding_plant_diverges_and_never_violates() {
    use std::process::ExitCode;
    let (path, ps) = plans("exploding", EXPLODING, &[("k.json", constant_net(2, 0.0))]);
    for (plan, samples) in ps.iter().zip([64, 2000]) {
        let lp = compile(plan);
        let stats = sample_block(&lp, samples, 5, samples as usize);
        assert_eq!((stats.violations, stats.diverged), (0, samples), "{}: {:?}", plan.scenario, stats.first);
        for s in &stats.kept {
            let blow_up = 1.0 / s.start[0];
            let at = s.diverged.expect("diverged");
            assert!(at <= blow_up + 1e-12 && at >= blow_up - 0.01, "x0 {}: diverged at {at}", s.start[0]);
            assert!(s.violation.is_none());
            assert!(s.record.states.iter().flatten().all(|v| v.is_finite()), "{:?}", s.record);
            assert!(s.record.times.iter().all(|t| *t < at));
        }
        // Diverged lanes are no candidates, and their margin is no attraction.
        let cell: Vec<[f64; 2]> = lp.sample_box.iter().map(|b| [b.0, b.1]).collect();
        let budget = Budget { samples: 256, starts: 4, local_steps: 10, seed: 2, deadline: None, stop: None };
        let validate = |_: &Counterexample| -> Result<Proof, String> { panic!("no candidate expected") };
        assert_eq!(falsify_loop(&lp, &cell, budget, Some(&validate)), Search::default());
        let mut b = lp.batch();
        let starts: Vec<f64> = (0..LANES).flat_map(|l| [0.5 + 0.5 * l as f64 / 63.0, 0.0]).collect();
        lp.run(&mut b, &starts, LANES, true, None);
        assert!(b.status.iter().all(|s| *s == DIVERGED));
        assert!(b.rob.iter().all(|r| *r == f64::INFINITY), "{:?}", b.rob);
    }
    // The command: no violation (exit 0), and no non-finite number in the trajectory file.
    let out = path.with_file_name("traj.json");
    assert_eq!(simulate_command(&path, 500, 1, None, Some(&out)), ExitCode::SUCCESS);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_no_null(&v, "");
    for block in v["blocks"].as_array().unwrap() {
        assert_eq!((&block["violations"], &block["diverged"]), (&serde_json::json!(0), &serde_json::json!(500)));
        for t in block["trajectories"].as_array().unwrap() {
            assert!(t["violation"].is_null() && t["diverged"]["at"].as_f64().is_some(), "{t}");
        }
    }
}

#[test]
fn the_step_size_control_is_deterministic_per_lane() {
    // Stiffness from a parameter: lanes with k near 3000 need about 2^9 times the first
    // try's sub-steps, lanes with k near 1 none; they share batches.
    let spec = "
system K { state x; state v; input u in [-2, 2]; param k in [1, 3000]; der x = v; der v = -k * v + u - x }
network n = \"n.json\"
planner P for K { every 0.2 s; u = 2 * n(x, v) }
scenario S for K { initial { x in [-1, 1]; v in [-1, 1] } unsafe hit { x >= 0.9 } horizon 2 s }
verify P on S {}
";
    let n = net(
        2,
        &[
            ("[[0.7, -0.3], [-0.5, 0.9], [0.2, 0.4]]", "[0.1, -0.2, 0.05]", "relu"),
            ("[[-0.8, 0.6, -0.4]]", "[0.02]", "tanh"),
        ],
    );
    let lp = one("adaptive", spec, &[("n.json", n)]);
    assert_eq!(lp.poly_degree(), None);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| sample_block(&lp, 3000, 11, 300))
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a, b);
    assert!(a.violations > 0 && a.violations < 3000, "{}", a.violations);
    assert_eq!(a.diverged, 0);
    assert_eq!(a.steps.fewest, DEFAULT_SUBSTEPS as u64);
    assert!(a.steps.most >= 4 * DEFAULT_SUBSTEPS as u64, "{:?}", a.steps);
    let bits = |s: &BlockStats| -> Vec<u64> {
        s.kept.iter().flat_map(|k| k.record.states.iter().flatten().map(|v| v.to_bits())).collect()
    };
    assert_eq!(bits(&a), bits(&b));
    // Alone, a lane takes the same sub-steps and gives the same bits as in any batch.
    for k in &a.kept {
        let (rec, v) = replay(&lp, &k.start);
        assert_eq!(rec, k.record);
        assert_eq!(v, k.violation);
    }
    // Stiff and soft lanes only, in batches of their own: each lane's bits as when mixed.
    let by_k = |stiff: bool| -> Vec<&Sampled> { a.kept.iter().filter(|s| (s.start[2] > 1000.0) == stiff).collect() };
    for group in [by_k(true), by_k(false)] {
        assert!(group.len() > 20);
        let starts: Vec<f64> = group.iter().take(LANES).flat_map(|s| s.start.clone()).collect();
        let n = group.len().min(LANES);
        let mut bt = lp.batch();
        let mut recs = vec![Record::default(); LANES];
        lp.run(&mut bt, &starts, n, false, Some(&mut recs));
        for (l, s) in group.iter().take(n).enumerate() {
            assert_eq!(recs[l], s.record, "sample {}", s.index);
        }
    }
}
