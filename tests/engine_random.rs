//! Soundness against plain simulation on random closed loops: random 2-state plants (linear,
//! or with a cubic or sine term), random small ReLU/tanh networks with an output scale,
//! saturation that sometimes binds, inexact periods. For every SAFE answer, trajectories
//! simulated here (RK4 at a fine step, the network evaluated in f64) lie in the report's
//! flowpipe at every checked time.

use hnnc::engine::{self, Options, Verdict};
use std::fmt::Write as _;
use std::path::PathBuf;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A random 2 -> 6 -> 1 network: hidden `act`, linear output.
struct Net {
    w1: Vec<[f64; 2]>,
    b1: Vec<f64>,
    w2: Vec<f64>,
    b2: f64,
    tanh: bool,
}

impl Net {
    fn random(r: &mut Rng) -> Net {
        let w1 = (0..6).map(|_| [r.range(-1.0, 1.0), r.range(-1.0, 1.0)]).collect();
        let b1 = (0..6).map(|_| r.range(-0.5, 0.5)).collect();
        let w2 = (0..6).map(|_| r.range(-1.0, 1.0)).collect();
        Net { w1, b1, w2, b2: r.range(-0.2, 0.2), tanh: r.next() < 0.5 }
    }
    #[allow(clippy::disallowed_methods)] // a plain reference evaluator, not a bound
    fn eval(&self, x: f64, y: f64) -> f64 {
        let h = self.w1.iter().zip(&self.b1).map(|(w, b)| {
            let z = w[0] * x + w[1] * y + b;
            if self.tanh { z.tanh() } else { z.max(0.0) }
        });
        h.zip(&self.w2).map(|(h, w)| h * w).sum::<f64>() + self.b2
    }
    fn json(&self) -> String {
        let rows =
            |w: &[[f64; 2]]| w.iter().map(|r| format!("[{:?}, {:?}]", r[0], r[1])).collect::<Vec<_>>().join(", ");
        let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
        format!(
            r#"{{"format": "hnnc-network", "version": 1, "inputs": 2, "layers": [
  {{"weights": [{}], "bias": [{}], "activation": "{}"}},
  {{"weights": [[{}]], "bias": [{:?}], "activation": "linear"}}]}}"#,
            rows(&self.w1),
            list(&self.b1),
            if self.tanh { "tanh" } else { "relu" },
            list(&self.w2),
            self.b2
        )
    }
}

struct Case {
    spec: String,
    net: Net,
    a: [[f64; 2]; 2],
    kind: u8,
    gain: f64,
    sat: f64,
    period: f64,
    steps: usize,
    init: [[f64; 2]; 2],
}

fn case(r: &mut Rng) -> Case {
    let net = Net::random(r);
    let a = [[r.range(-1.0, 0.5), r.range(-1.0, 1.0)], [r.range(-1.0, 1.0), r.range(-1.0, 0.5)]];
    let kind = (r.next() * 3.0) as u8;
    let gain = r.range(0.5, 2.0);
    let sat = r.range(0.3, 2.0);
    let period = [0.1, 0.2, 0.25, 0.3][(r.next() * 4.0) as usize % 4];
    let steps = 4 + (r.next() * 8.0) as usize;
    let c = [r.range(-1.0, 1.0), r.range(-1.0, 1.0)];
    let w = [r.range(0.01, 0.2), r.range(0.01, 0.2)];
    let init = [[c[0] - w[0], c[0] + w[0]], [c[1] - w[1], c[1] + w[1]]];
    let extra = match kind {
        0 => String::new(),
        1 => " - 0.5 * x^3".to_string(),
        _ => " + 0.3 * sin(y)".to_string(),
    };
    let mut spec = String::new();
    let _ = writeln!(spec, "system P {{ state x; state y; input u in [{:?}, {:?}]", -sat, sat);
    let _ = writeln!(spec, "  der x = {:?} * x + {:?} * y{extra}", a[0][0], a[0][1]);
    let _ = writeln!(spec, "  der y = {:?} * x + {:?} * y + u }}", a[1][0], a[1][1]);
    let _ = writeln!(spec, "network n = \"net.json\"");
    let _ = writeln!(spec, "planner C for P {{ every {period} s; u = {gain:?} * n(x, y) }}");
    let horizon = period * steps as f64;
    let _ = writeln!(
        spec,
        "scenario S for P {{ initial {{ x in [{:?}, {:?}]; y in [{:?}, {:?}] }}; horizon {} s }}",
        init[0][0],
        init[0][1],
        init[1][0],
        init[1][1],
        format_args!("{horizon:.2}")
    );
    let _ = writeln!(spec, "verify C on S {{ samples 16 }}");
    Case { spec, net, a, kind, gain, sat, period, steps, init }
}

#[allow(clippy::disallowed_methods)] // plain simulation
fn rhs(c: &Case, s: [f64; 2], u: f64) -> [f64; 2] {
    let extra = match c.kind {
        0 => 0.0,
        1 => -0.5 * s[0].powi(3),
        _ => 0.3 * s[1].sin(),
    };
    [c.a[0][0] * s[0] + c.a[0][1] * s[1] + extra, c.a[1][0] * s[0] + c.a[1][1] * s[1] + u]
}

#[test]
fn random_closed_loops_stay_inside_their_flowpipes() {
    let mut r = Rng(0x2545_f491_4f6c_dd1d);
    let dir: PathBuf = std::env::temp_dir().join(format!("hnnc-engine-random-{}", std::process::id()));
    let mut safe = 0;
    for k in 0..24 {
        let c = case(&mut r);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("net.json"), c.net.json()).unwrap();
        std::fs::write(dir.join("spec.hnn"), &c.spec).unwrap();
        let checked =
            hnnc::check::check_file(&dir.join("spec.hnn"), &hnnc::check::DiskFiles, &hnnc::check::Options::from_env());
        assert!(!checked.has_errors(), "case {k}: {:?}\n{}", checked.diagnostics, c.spec);
        let plan = hnnc::plan::build(&checked.model, &checked.sources, "random").plans.remove(0);
        assert_eq!(plan.setup.horizon_steps, c.steps, "case {k}");
        let nets = hnnc::sim::load_networks(&plan).unwrap();
        let t0 = std::time::Instant::now();
        let res = engine::verify(
            &plan,
            &nets,
            Options { time_limit_s: Some(5.0), progress: None, interrupt: None, flowpipe_always: false, region: None },
        );
        eprintln!("case {k}: {} in {:.2} s, {} cells", res.verdict, t0.elapsed().as_secs_f64(), res.stats.cells);
        // No unsafe set: the answer is SAFE, or UNKNOWN when the enclosures blow up.
        assert_ne!(res.verdict, Verdict::Unsafe, "case {k}: {}", res.reason);
        if res.verdict != Verdict::Safe {
            continue;
        }
        safe += 1;
        // Per step: the hull of its entries (one branch here).
        let boxes: Vec<&engine::Entry> = res.flowpipe.iter().collect();
        assert_eq!(boxes.len(), c.steps, "case {k}");
        let sub = 50;
        for i in 0..60 {
            let mut s = [r.range(c.init[0][0], c.init[0][1]), r.range(c.init[1][0], c.init[1][1])];
            if i < 4 {
                s = [c.init[0][i & 1], c.init[1][i >> 1]];
            }
            for (step, e) in boxes.iter().enumerate() {
                assert_eq!(e.step, step);
                let u = (c.gain * c.net.eval(s[0], s[1])).clamp(-c.sat, c.sat);
                let h = c.period / sub as f64;
                for j in 0..=sub {
                    for (d, b) in e.bounds.iter().enumerate() {
                        assert!(
                            b.lo() - 1e-9 <= s[d] && s[d] <= b.hi() + 1e-9,
                            "case {k}, trajectory {i}, step {step}, sub-step {j}: {s:?} outside {:?}\n{}",
                            e.bounds,
                            c.spec
                        );
                    }
                    if j == sub {
                        break;
                    }
                    let k1 = rhs(&c, s, u);
                    let k2 = rhs(&c, [s[0] + 0.5 * h * k1[0], s[1] + 0.5 * h * k1[1]], u);
                    let k3 = rhs(&c, [s[0] + 0.5 * h * k2[0], s[1] + 0.5 * h * k2[1]], u);
                    let k4 = rhs(&c, [s[0] + h * k3[0], s[1] + h * k3[1]], u);
                    for d in 0..2 {
                        s[d] += h / 6.0 * (k1[d] + 2.0 * k2[d] + 2.0 * k3[d] + k4[d]);
                    }
                }
            }
        }
    }
    assert!(safe >= 12, "only {safe} of 24 random loops were proved SAFE");
}
