//! Random but well-formed `.hnn` specs and the hand-made networks they call, a pure
//! function of a `u64` seed.
//!
//! Generation has two phases. [`draft`] chooses the plant, networks, planners, scenarios
//! (initial sets, timed updates, horizons) and verify blocks; [`Draft::finish`] then places
//! the sets (unsafe, goals, reach obligations, windows, expected windows) relative to where
//! trajectories of the draft actually go (a probe simulated by the harness), so that the
//! verdicts mix SAFE and UNSAFE instead of being trivially one or the other. The sets
//! chosen do not change the dynamics, so the probe stays valid.
//!
//! Sizes are small so that the engine answers in a few seconds: 1 to 3 continuous states
//! (plus clocks and discrete states), periods 0.1 to 0.5 s, 2 to 8 control steps.

use super::expr::{Cmp, Cond, E, bin, num, signed, var};
use super::net::{Layer, Net};
use super::rng::Rng;
use std::fmt::Write as _;

/// `n / 10^digits` as a decimal literal, without trailing zeros (`-125, 2` is `-1.25`).
pub fn dec_text(n: i64, digits: u32) -> String {
    let p = 10i64.pow(digits);
    let (sign, a) = if n < 0 { ("-", -n) } else { ("", n) };
    let (int, frac) = (a / p, a % p);
    if frac == 0 {
        return format!("{sign}{int}");
    }
    let mut f = format!("{frac:0width$}", width = digits as usize);
    while f.ends_with('0') {
        f.pop();
    }
    format!("{sign}{int}.{f}")
}

/// A value rounded to 3 decimals, as a literal.
pub fn dec3(v: f64) -> String {
    dec_text((v * 1000.0).round() as i64, 3)
}

/// A random decimal in `[lo, hi]` with `digits` places.
fn rdec(r: &mut Rng, lo: f64, hi: f64, digits: u32) -> String {
    let p = 10i64.pow(digits) as f64;
    dec_text(r.int((lo * p).round() as i64, (hi * p).round() as i64), digits)
}

/// A random decimal with a sign chosen so that the literal is not zero.
fn rcoef(r: &mut Rng, lo: f64, hi: f64) -> String {
    let digits = if r.chance(0.7) { 1 } else { 2 };
    let t = rdec(r, lo, hi, digits);
    if t.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { "0.5".into() } else { t }
}

/// Hundredths of a second as a literal.
pub fn secs(h: i64) -> String {
    dec_text(h, 2)
}

#[derive(Debug, Clone)]
pub enum Trigger {
    Once,
    /// Every this many control steps.
    Every(i64),
    OnUpdate,
}

#[derive(Debug, Clone)]
pub enum Source {
    Net(String, Vec<E>),
    /// `[n0, n1, ...][index](args)`.
    Switch(Vec<String>, E, Vec<E>),
    /// `rule(features)`.
    Rule(Vec<E>),
    /// `behavior { rules }`.
    Bare,
}

#[derive(Debug, Clone)]
pub enum Select {
    /// `(mode, condition)`; `None` is `otherwise` (the last rule).
    Rules(Vec<(String, Option<Cond>)>),
    Argmax(Vec<String>),
}

#[derive(Debug, Clone)]
pub enum Body {
    /// Input assignments and resets of discrete states.
    Single(Vec<(String, E)>),
    Hier {
        source: Source,
        select: Select,
        modes: Vec<(String, Vec<(String, E)>)>,
    },
}

#[derive(Debug, Clone)]
pub struct Planner {
    pub name: String,
    pub trigger: Option<Trigger>,
    pub body: Body,
}

#[derive(Debug, Clone)]
pub enum Init {
    In(String, String),
    Eq(String),
}

#[derive(Debug, Clone)]
pub struct Update {
    pub clock: String,
    /// The time as written, in hundredths of a second of the clock's own time.
    pub time: i64,
    pub assigns: Vec<(String, E)>,
}

#[derive(Debug, Clone)]
pub struct SetItem {
    /// `unsafe`, `goal` or `reach`.
    pub kind: &'static str,
    pub name: String,
    pub constraints: Vec<Cmp>,
    /// The step of a reach obligation.
    pub step: Option<usize>,
}

#[derive(Debug, Clone)]
pub struct Window {
    pub name: String,
    pub state: String,
    pub lo: String,
    pub hi: String,
    pub avoid: Vec<Cmp>,
}

#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub initial: Vec<(String, Init)>,
    pub updates: Vec<Update>,
    pub steps: usize,
    pub sets: Vec<SetItem>,
    pub windows: Vec<Window>,
}

#[derive(Debug, Clone)]
pub struct Verify {
    pub planner: usize,
    pub scenario: usize,
    pub options: Vec<String>,
    /// The trigger the block overrides the planner's with.
    pub trigger: Option<Trigger>,
    pub expect: Option<String>,
}

/// A spec before its sets are placed, and after ([`Draft::finish`]).
#[derive(Debug, Clone)]
pub struct Draft {
    pub seed: u64,
    rng: Rng,
    /// Every state in declaration order (the plan's order).
    pub states: Vec<String>,
    /// The continuous states (not clocks, not discrete).
    pub cont: Vec<String>,
    /// Clocks and their start, in hundredths.
    pub clocks: Vec<(String, i64)>,
    /// Discrete states (`der = 0`): `g` (timed updates) and `m` (planner memory).
    pub discrete: Vec<String>,
    pub inputs: Vec<(String, Option<(String, String)>)>,
    pub param: Option<(String, String)>,
    /// Named constants (`const gain = 0.3`).
    pub consts: Vec<(String, String)>,
    /// `der` per state, in declaration order.
    pub der: Vec<E>,
    pub nets: Vec<(String, Net)>,
    /// Control period in hundredths of a second.
    pub period: i64,
    pub planners: Vec<Planner>,
    pub scenarios: Vec<Scenario>,
    pub verifies: Vec<Verify>,
}

/// What the harness tells [`Draft::finish`]: per scenario, the states reached by sampled
/// trajectories of the draft (plan order), and per control step the states before that
/// step's updates.
pub struct Probe {
    pub points: Vec<Vec<Vec<f64>>>,
    pub at_steps: Vec<Vec<Vec<Vec<f64>>>>,
}

const MODE_NAMES: [&str; 3] = ["md0", "md1", "md2"];

impl Draft {
    fn has(&self, s: &str) -> bool {
        self.states.iter().any(|x| x == s)
    }

    fn index(&self, s: &str) -> usize {
        self.states.iter().position(|x| x == s).unwrap_or(0)
    }

    /// A random small network `inputs -> hidden -> outputs`; returns its name.
    fn new_net(&mut self, r: &mut Rng, inputs: usize, outputs: usize) -> String {
        let name = format!("n{}", self.nets.len());
        let net = random_net(r, inputs, outputs);
        self.nets.push((name.clone(), net));
        name
    }

    /// A network of the same shape (for a network list).
    fn new_net_like(&mut self, r: &mut Rng, like: &str) -> String {
        let (i, o) = self.nets.iter().find(|n| n.0 == like).map_or((1, 1), |n| (n.1.inputs, n.1.outputs()));
        self.new_net(r, i, o)
    }

    /// An argument of a network or a feature: a state, a difference, a scaled state.
    fn feature(&self, r: &mut Rng) -> E {
        let x = r.pick(&self.cont).clone();
        match r.below(8) {
            0 if self.cont.len() > 1 => {
                let y = r.pick(&self.cont).clone();
                bin('-', var(&x), var(&y))
            }
            1 => bin('*', num(rdec(r, 0.2, 2.0, 1)), var(&x)),
            2 if !self.clocks.is_empty() => {
                let (c, start) = self.clocks[0].clone();
                bin('-', var(&c), num(secs(start + self.period)))
            }
            3 if !self.discrete.is_empty() => var(&r.pick(&self.discrete).clone()),
            4 => bin('+', var(&x), num(rdec(r, 0.1, 1.0, 1))),
            _ => var(&x),
        }
    }

    fn net_args(&self, r: &mut Rng, n: usize) -> Vec<E> {
        (0..n).map(|_| self.feature(r)).collect()
    }

    /// A comparison over the states (and the behavior network's outputs in rules).
    fn comparison(&self, r: &mut Rng, behavior: Option<(&str, usize)>) -> Cmp {
        let ops = ["<", "<=", ">", ">="];
        let lhs = match behavior {
            Some((n, outs)) if r.chance(0.7) => {
                if outs == 1 {
                    var(n)
                } else {
                    E::Out(n.to_string(), r.below(outs))
                }
            }
            _ => {
                if !self.discrete.is_empty() && r.chance(0.15) {
                    let d = r.pick(&self.discrete).clone();
                    let op = *r.pick(&["==", "<", ">="]);
                    return Cmp {
                        not: r.chance(0.2),
                        operands: vec![var(&d), num(r.int(0, 2).to_string())],
                        ops: vec![op],
                    };
                }
                self.feature(r)
            }
        };
        let c = rdec(r, -1.0, 1.0, 2);
        if r.chance(0.2) {
            // A chain `a <= lhs < b`.
            let hi = rdec(r, 0.0, 1.5, 2);
            let lo = rdec(r, -1.5, 0.0, 2);
            return Cmp {
                not: r.chance(0.2),
                operands: vec![signed(&lo), lhs, signed(&hi)],
                ops: vec![*r.pick(&["<", "<="]), *r.pick(&["<", "<="])],
            };
        }
        Cmp { not: r.chance(0.15), operands: vec![lhs, signed(&c)], ops: vec![*r.pick(&ops)] }
    }

    fn condition(&self, r: &mut Rng, behavior: Option<(&str, usize)>) -> Cond {
        let disjuncts = if r.chance(0.2) { 2 } else { 1 };
        Cond(
            (0..disjuncts)
                .map(|_| {
                    let n = if r.chance(0.25) { 2 } else { 1 };
                    (0..n).map(|_| self.comparison(r, behavior)).collect()
                })
                .collect(),
        )
    }

    /// A control law's value: networks, feedback, `abs`, `min`/`max` of 2 to 4 arguments,
    /// `clamp`, conditionals, products, powers.
    fn control(&mut self, r: &mut Rng, depth: u32) -> E {
        let x = r.pick(&self.cont).clone();
        let leafy = depth == 0;
        let pick = if leafy { r.below(4) } else { r.below(17) };
        match pick {
            0 => {
                // A network term `c * n(args)` or `n(args)[i]`.
                let inputs = 1 + r.below(self.cont.len().clamp(1, 3));
                if r.chance(0.25) {
                    let outs = 2;
                    let n = self.new_net(r, inputs, outs);
                    let args = self.net_args(r, inputs);
                    E::Net(n, args, Some(r.below(outs)))
                } else {
                    let n = self.new_net(r, inputs, 1);
                    let args = self.net_args(r, inputs);
                    bin('*', num(rdec(r, 0.5, 2.0, 1)), E::Net(n, args, None))
                }
            }
            1 => {
                // Linear feedback `-a * x - b * y + c`.
                let mut e = E::Neg(Box::new(bin('*', num(rdec(r, 0.2, 2.0, 1)), var(&x))));
                if self.cont.len() > 1 && r.chance(0.5) {
                    let y = r.pick(&self.cont).clone();
                    e = bin(if r.chance(0.5) { '-' } else { '+' }, e, bin('*', num(rdec(r, 0.1, 1.5, 1)), var(&y)));
                }
                if r.chance(0.4) {
                    e = bin('+', e, num(rdec(r, 0.0, 0.5, 2)));
                }
                e
            }
            2 => signed(&rdec(r, -1.0, 1.0, 1)),
            3 => var(&x),
            4 => E::Call("abs", vec![self.control(r, depth - 1)]),
            5 | 6 => {
                let n = 2 + r.below(3);
                let f = if r.chance(0.5) { "min" } else { "max" };
                E::Call(f, (0..n).map(|_| self.control(r, depth - 1)).collect())
            }
            7 => {
                let lo = rdec(r, -1.0, -0.1, 1);
                let hi = rdec(r, 0.1, 1.0, 1);
                E::Call("clamp", vec![self.control(r, depth - 1), signed(&lo), num(hi)])
            }
            8 | 9 => {
                let arms = if r.chance(0.35) { 2 } else { 1 };
                let arms = (0..arms).map(|_| (self.condition(r, None), self.control(r, depth - 1))).collect();
                E::If(arms, Box::new(self.control(r, depth - 1)))
            }
            10 => {
                if r.chance(0.5) {
                    E::Neg(Box::new(E::Pow(Box::new(var(&x)), 2)))
                } else {
                    let y = r.pick(&self.cont).clone();
                    bin('*', bin('*', num(rdec(r, 0.2, 1.0, 1)), var(&x)), var(&y))
                }
            }
            11 => E::Neg(Box::new(self.control(r, depth - 1))),
            12 => match r.below(3) {
                0 => E::Call("tanh", vec![self.control(r, depth - 1)]),
                1 => E::Call("exp", vec![E::Neg(Box::new(E::Pow(Box::new(var(&x)), 2)))]),
                _ => E::Call("sqrt", vec![bin('+', E::Call("abs", vec![self.control(r, depth - 1)]), num("0.1"))]),
            },
            13 => bin('/', self.control(r, depth - 1), num(rdec(r, 1.5, 4.0, 1))),
            14 if self.param.is_some() => bin('*', var("k"), self.control(r, depth - 1)),
            15 if !self.consts.is_empty() => bin('*', var("gain"), self.control(r, depth - 1)),
            _ => {
                // `if c * n(args) > a then A else B`: a network in a condition.
                let inputs = 1 + r.below(self.cont.len().clamp(1, 3));
                let n = self.new_net(r, inputs, 1);
                let args = self.net_args(r, inputs);
                let lhs = bin('*', num(rdec(r, 0.5, 2.0, 1)), E::Net(n, args, None));
                let ops: [&'static str; 3] = [">", "<=", "<"];
                let op = ops[r.below(3)];
                let c = super::expr::Cond::cmp(lhs, op, signed(&rdec(r, -0.5, 0.5, 2)));
                E::If(vec![(c, self.control(r, depth - 1))], Box::new(self.control(r, depth - 1)))
            }
        }
    }

    /// The assignments of one control law: every input, and maybe resets of discrete
    /// states (`m` always when `reset_m`).
    fn law(&mut self, r: &mut Rng, depth: u32, reset_m: bool) -> Vec<(String, E)> {
        let inputs: Vec<String> = self.inputs.iter().map(|i| i.0.clone()).collect();
        let mut out: Vec<(String, E)> = inputs.iter().map(|u| (u.clone(), self.control(r, depth))).collect();
        if self.has("m") && (reset_m || r.chance(0.3)) {
            let v = match r.below(6) {
                0 => bin('+', var("m"), num("1")),
                1 => bin('-', num("1"), var("m")),
                2 => bin('+', var("m"), num("0.5")),
                _ => {
                    let v: &&str = r.pick(&["0", "1", "2", "0.5", "1.5", "-0.3", "0.49", "2.6", "1.4999"]);
                    signed(v)
                }
            };
            out.push(("m".into(), v));
        }
        if self.has("g") && r.chance(0.15) {
            out.push(("g".into(), bin('*', num("0.5"), var("g"))));
        }
        if r.chance(0.5) {
            out.reverse();
        }
        out
    }

    fn planner(&mut self, r: &mut Rng, name: String, kind: usize) -> Planner {
        let n_modes = 2 + r.below(2);
        let modes: Vec<String> = MODE_NAMES[..n_modes].iter().map(|s| s.to_string()).collect();
        let body = match kind {
            0 => Body::Single(self.law(r, 2, false)),
            _ => {
                let (source, select) = match kind {
                    1 => {
                        let outs = if r.chance(0.3) { 2 } else { 1 };
                        let inputs = 1 + r.below(self.cont.len().min(3));
                        let n = self.new_net(r, inputs, outs);
                        let args = self.net_args(r, inputs);
                        let rules = self.rules(r, &modes, Some((&n, outs)));
                        (Source::Net(n, args), Select::Rules(rules))
                    }
                    2 => {
                        let inputs = 1 + r.below(self.cont.len().min(3));
                        let n = self.new_net(r, inputs, n_modes);
                        let args = self.net_args(r, inputs);
                        (Source::Net(n, args), Select::Argmax(modes.clone()))
                    }
                    3 => {
                        let inputs = 1 + r.below(self.cont.len().min(3));
                        let first = self.new_net(r, inputs, n_modes);
                        let mut nets = vec![first.clone()];
                        for _ in 0..1 + r.below(2) {
                            nets.push(self.new_net_like(r, &first));
                        }
                        let index = match r.below(6) {
                            0 => bin('+', var("m"), num("0.5")),
                            1 => bin('*', num("2"), var("m")),
                            2 => {
                                let x = r.pick(&self.cont).clone();
                                bin('+', var(&x), num("0.5"))
                            }
                            _ => var("m"),
                        };
                        let args = self.net_args(r, inputs);
                        (Source::Switch(nets, index, args), Select::Argmax(modes.clone()))
                    }
                    _ => {
                        let source = if r.chance(0.5) {
                            let n = 1 + r.below(2);
                            Source::Rule(self.net_args(r, n))
                        } else {
                            Source::Bare
                        };
                        (source, Select::Rules(self.rules(r, &modes, None)))
                    }
                };
                let reset_m = matches!(source, Source::Switch(..));
                let mut blocks = Vec::new();
                for m in &modes {
                    let law = self.law(r, 1, reset_m);
                    blocks.push((m.clone(), law));
                }
                if r.chance(0.4) {
                    blocks.reverse();
                }
                Body::Hier { source, select, modes: blocks }
            }
        };
        Planner { name, trigger: None, body }
    }

    /// Rules naming every mode, the last `otherwise`.
    fn rules(&self, r: &mut Rng, modes: &[String], behavior: Option<(&str, usize)>) -> Vec<(String, Option<Cond>)> {
        let mut order: Vec<String> = modes.to_vec();
        // Shuffle.
        for i in (1..order.len()).rev() {
            let j = r.below(i + 1);
            order.swap(i, j);
        }
        let mut rules: Vec<(String, Option<Cond>)> =
            order[..order.len() - 1].iter().map(|m| (m.clone(), Some(self.condition(r, behavior)))).collect();
        if r.chance(0.25) {
            // A mode named twice.
            let again = r.pick(&order).clone();
            rules.push((again, Some(self.condition(r, behavior))));
        }
        rules.push((order[order.len() - 1].clone(), None));
        rules
    }

    fn scenario(&mut self, r: &mut Rng, name: String) -> Scenario {
        let steps = 2 + r.below(if self.period >= 40 { 5 } else { 7 });
        let mut initial = Vec::new();
        for s in self.states.clone() {
            let init = if let Some((_, start)) = self.clocks.iter().find(|c| c.0 == s) {
                Init::Eq(secs(*start))
            } else if s == "g" {
                Init::Eq(rcoef(r, -1.0, 1.5))
            } else if s == "m" {
                Init::Eq(r.pick(&["0", "1", "0", "2"]).to_string())
            } else if r.chance(0.15) {
                {
                    let digits = if r.chance(0.5) { 1 } else { 2 };
                    Init::Eq(rdec(r, -1.0, 1.0, digits))
                }
            } else {
                let digits = if r.chance(0.8) { 2 } else { 3 };
                let p = 10i64.pow(digits);
                let c = r.int(-p, p);
                let w = r.int(p / 100, p / 8).max(1);
                Init::In(dec_text(c - w, digits), dec_text(c + w, digits))
            };
            initial.push((s, init));
        }
        if r.chance(0.3) {
            let k = r.below(initial.len());
            let last = initial.len() - 1;
            initial.swap(k, last);
        }
        let mut updates = Vec::new();
        if !self.clocks.is_empty() && r.chance(0.75) {
            let n = 1 + r.below(3);
            let js = [0, 1, steps / 2, steps.saturating_sub(1), steps, 1];
            for k in 0..n {
                let (clock, start) = r.pick(&self.clocks).clone();
                let j = if k > 0 && r.chance(0.4) {
                    // The same step as the previous update (maybe by another clock).
                    updates.last().map_or(0, |u: &(usize, Update)| u.0)
                } else {
                    *r.pick(&js)
                };
                let assigns = self.update_assigns(r, k > 0);
                updates.push((j, Update { clock, time: start + j as i64 * self.period, assigns }));
            }
        }
        let updates = updates.into_iter().map(|u| u.1).collect();
        Scenario { name, initial, updates, steps, sets: Vec::new(), windows: Vec::new() }
    }

    fn update_assigns(&self, r: &mut Rng, later: bool) -> Vec<(String, E)> {
        let mut targets: Vec<String> = self.discrete.clone();
        targets.extend(self.cont.iter().cloned());
        let n = if targets.len() > 1 && r.chance(0.3) { 2 } else { 1 };
        let mut out: Vec<(String, E)> = Vec::new();
        for _ in 0..n {
            let t = if self.has("g") && r.chance(0.6) { "g".to_string() } else { r.pick(&targets).clone() };
            if out.iter().any(|o| o.0 == t) {
                continue;
            }
            let v = if t == "m" {
                match r.below(3) {
                    0 => bin('+', var("m"), num("1")),
                    1 => num("1"),
                    _ => num("0.5"),
                }
            } else if t == "g" {
                match r.below(6) {
                    0 if later => bin('*', var("g"), num("3")),
                    1 => num("1"),
                    2 => E::Neg(Box::new(var("g"))),
                    3 => bin('+', var("g"), num(rdec(r, 0.1, 1.0, 1))),
                    4 => var(&r.pick(&self.cont).clone()),
                    _ => signed(&rcoef(r, -1.0, 1.0)),
                }
            } else {
                let other = r.pick(&self.cont).clone();
                match r.below(4) {
                    0 => bin('+', var(&t), num(rdec(r, 0.05, 0.3, 2))),
                    1 => E::Neg(Box::new(var(&t))),
                    2 => var(&other),
                    _ => bin('*', num("0.5"), var(&t)),
                }
            };
            out.push((t, v));
        }
        // Simultaneous assignments: a swap when two continuous states are updated.
        if self.cont.len() > 1 && r.chance(0.1) {
            let (a, b) = (self.cont[0].clone(), self.cont[1].clone());
            out = vec![(a.clone(), var(&b)), (b, var(&a))];
        }
        out
    }

    fn index_text(&self, s: &str) -> usize {
        self.index(s)
    }
}

fn random_net(r: &mut Rng, inputs: usize, outputs: usize) -> Net {
    let w = |r: &mut Rng| rdec(r, -1.0, 1.0, 2).parse::<f64>().unwrap_or(0.0);
    let b = |r: &mut Rng| rdec(r, -0.5, 0.5, 2).parse::<f64>().unwrap_or(0.0);
    let hidden = if r.chance(0.25) { 2 } else { 1 };
    let mut layers = Vec::new();
    let mut width = inputs;
    for _ in 0..hidden {
        let n = 2 + r.below(3);
        let act = *r.pick(&["relu", "relu", "tanh", "tanh", "sigmoid"]);
        layers.push(Layer {
            weights: (0..n).map(|_| (0..width).map(|_| w(r)).collect()).collect(),
            bias: (0..n).map(|_| b(r)).collect(),
            activation: act.into(),
        });
        width = n;
    }
    let out_act = if r.chance(0.6) { "linear" } else { "tanh" };
    layers.push(Layer {
        weights: (0..outputs).map(|_| (0..width).map(|_| w(r)).collect()).collect(),
        bias: (0..outputs).map(|_| b(r)).collect(),
        activation: out_act.into(),
    });
    let mut net = Net {
        inputs,
        layers,
        input_offset: vec![0.0; inputs],
        input_scale: vec![1.0; inputs],
        output_offset: vec![0.0; outputs],
        output_scale: vec![1.0; outputs],
    };
    if r.chance(0.15) {
        net.input_offset = (0..inputs).map(|_| rdec(r, -0.5, 0.5, 1).parse().unwrap_or(0.0)).collect();
        net.input_scale = (0..inputs).map(|_| rdec(r, 0.5, 2.0, 1).parse().unwrap_or(1.0)).collect();
    }
    if r.chance(0.15) {
        net.output_scale = (0..outputs).map(|_| rdec(r, 0.5, 3.0, 1).parse().unwrap_or(1.0)).collect();
    }
    net
}

/// A sum of signed terms `c * e` as an expression.
fn sum(terms: Vec<(String, E)>) -> E {
    let mut acc: Option<E> = None;
    for (c, e) in terms {
        let neg = c.starts_with('-');
        let mag = c.trim_start_matches('-').to_string();
        let term = if mag == "1" { e } else { bin('*', num(mag), e) };
        acc = Some(match acc {
            None if neg => E::Neg(Box::new(term)),
            None => term,
            Some(a) => bin(if neg { '-' } else { '+' }, a, term),
        });
    }
    acc.unwrap_or_else(|| num("0"))
}

/// The draft of the spec of `seed`.
pub fn draft(seed: u64) -> Draft {
    let mut r = Rng::new(seed);
    let n_cont = *r.pick(&[1, 1, 2, 2, 2, 3]);
    let cont: Vec<String> = ["x", "y", "z"][..n_cont].iter().map(|s| s.to_string()).collect();
    let mut clocks = Vec::new();
    if r.chance(0.6) {
        clocks.push(("t".to_string(), *r.pick(&[0, 0, 0, 50, 100, 600])));
        if r.chance(0.25) {
            let start = clocks[0].1;
            clocks.push(("c".to_string(), *r.pick(&[20, 150, 0]).max(&(start + 30))));
        }
    }
    // Planner kinds: 0 single, 1 network rules, 2 network argmax, 3 network list, 4 expert rules.
    let n_planners = if r.chance(0.3) { 2 } else { 1 };
    let kinds: Vec<usize> = (0..n_planners).map(|_| *r.pick(&[0, 0, 1, 2, 3, 4])).collect();
    let mut discrete = Vec::new();
    if r.chance(0.45) {
        discrete.push("g".to_string());
    }
    if kinds.contains(&3) || r.chance(0.3) {
        discrete.push("m".to_string());
    }
    let mut states: Vec<String> = cont.clone();
    states.extend(clocks.iter().map(|c| c.0.clone()));
    states.extend(discrete.iter().cloned());
    if r.chance(0.4) {
        // Declaration order is not the natural one.
        let by = 1 + r.below(states.len());
        states.rotate_left(by);
    }
    let n_inputs = if r.chance(0.25) { 2 } else { 1 };
    let inputs: Vec<(String, Option<(String, String)>)> = ["u", "w"][..n_inputs]
        .iter()
        .map(|u| {
            let bounds = r.chance(0.8).then(|| {
                let dl = *r.pick(&[1, 1, 2]);
                let lo = rdec(&mut r, -2.0, 0.3, dl);
                let lo_v: f64 = lo.parse().unwrap_or(-1.0);
                let dh = *r.pick(&[1, 1, 2]);
                let hi = rdec(&mut r, lo_v.max(0.0) + 0.1, 2.0, dh);
                (lo, hi)
            });
            (u.to_string(), bounds)
        })
        .collect();
    let param = r.chance(0.35).then(|| {
        let lo = rdec(&mut r, 0.5, 1.0, 2);
        let w = rdec(&mut r, 0.05, 0.3, 2);
        let hi =
            dec_text(((lo.parse::<f64>().unwrap_or(0.9) + w.parse::<f64>().unwrap_or(0.1)) * 100.0).round() as i64, 2);
        (lo, hi)
    });
    let period = *r.pick(&[10, 20, 25, 30, 40, 50]);
    let mut d = Draft {
        seed,
        rng: r.fork(0x5e7),
        states,
        cont,
        clocks,
        discrete,
        inputs,
        param,
        consts: Vec::new(),
        der: Vec::new(),
        nets: Vec::new(),
        period,
        planners: Vec::new(),
        scenarios: Vec::new(),
        verifies: Vec::new(),
    };
    if r.chance(0.3) {
        let digits = *r.pick(&[1, 2, 3]);
        d.consts.push(("gain".to_string(), rdec(&mut r, 0.2, 1.5, digits)));
    }
    d.der = d.states.clone().iter().map(|s| d.derivative(&mut r, s)).collect();
    let n_scen = if r.chance(0.3) { 2 } else { 1 };
    for k in 0..n_scen {
        let s = d.scenario(&mut r, format!("S{k}"));
        d.scenarios.push(s);
    }
    for (k, kind) in kinds.iter().enumerate() {
        let name = if *kind == 0 { format!("C{k}") } else { format!("H{k}") };
        let p = d.planner(&mut r, name, *kind);
        d.planners.push(p);
    }
    // Verify blocks: every planner and every scenario at least once, at most 3 blocks.
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for p in 0..d.planners.len() {
        pairs.push((p, r.below(d.scenarios.len())));
    }
    for s in 0..d.scenarios.len() {
        if !pairs.iter().any(|x| x.1 == s) {
            pairs.push((r.below(d.planners.len()), s));
        }
    }
    pairs.truncate(3);
    for (p, s) in pairs {
        let v = d.verify_block(&mut r, p, s);
        d.verifies.push(v);
    }
    // Planner triggers: `on update` only where every block of the planner has updates.
    for p in 0..d.planners.len() {
        if !matches!(d.planners[p].body, Body::Hier { .. }) {
            continue;
        }
        let all_updates =
            d.verifies.iter().filter(|v| v.planner == p).all(|v| !d.scenarios[v.scenario].updates.is_empty());
        d.planners[p].trigger = match r.below(8) {
            0 | 1 => None,
            2 | 3 => Some(Trigger::Once),
            4 | 5 => Some(Trigger::Every(1 + r.int(0, 2))),
            _ if all_updates => Some(Trigger::OnUpdate),
            _ => Some(Trigger::Every(1)),
        };
    }
    d
}

impl Draft {
    fn derivative(&self, r: &mut Rng, s: &str) -> E {
        if self.clocks.iter().any(|c| c.0 == s) {
            return num("1");
        }
        if self.discrete.iter().any(|c| c == s) {
            return num("0");
        }
        let mut terms: Vec<(String, E)> = Vec::new();
        for y in &self.cont {
            if r.chance(0.55) {
                let c = if y == s { rcoef(r, -1.0, 0.3) } else { rcoef(r, -1.0, 1.0) };
                terms.push((c, var(y)));
            }
        }
        for (u, _) in &self.inputs {
            if r.chance(0.75) || terms.is_empty() {
                let c = rcoef(r, -1.5, 1.5);
                match &self.param {
                    Some(_) if r.chance(0.4) => terms.push((c, bin('*', var("k"), var(u)))),
                    _ => terms.push((c, var(u))),
                }
            }
        }
        if r.chance(0.35) {
            let x = r.pick(&self.cont).clone();
            let y = r.pick(&self.cont).clone();
            let e = match r.below(5) {
                0 => bin('*', var(&x), var(&y)),
                1 => E::Call("sin", vec![var(&x)]),
                2 => E::Call("cos", vec![var(&y)]),
                3 => E::Pow(Box::new(var(&x)), 2),
                _ => bin('*', var(&x), var(&self.inputs[0].0)),
            };
            terms.push((rcoef(r, -0.4, 0.4), e));
        }
        if self.has("g") && r.chance(0.6) {
            terms.push((rcoef(r, 0.2, 1.0), var("g")));
        }
        if self.has("m") && r.chance(0.3) {
            terms.push((rcoef(r, -0.5, 0.5), var("m")));
        }
        if self.param.is_some() && r.chance(0.3) {
            let x = r.pick(&self.cont).clone();
            terms.push((rcoef(r, -0.5, 0.5), bin('*', var("k"), var(&x))));
        }
        if r.chance(0.25) {
            terms.push((rcoef(r, -0.5, 0.5), num("1")));
        }
        if !self.consts.is_empty() && r.chance(0.3) {
            let x = r.pick(&self.cont).clone();
            terms.push((rcoef(r, -0.5, 0.5), bin('*', var("gain"), var(&x))));
        }
        sum(terms)
    }

    fn verify_block(&self, r: &mut Rng, p: usize, s: usize) -> Verify {
        let mut options = Vec::new();
        if r.chance(0.9) {
            options.push(format!("samples {}", r.pick(&[64, 128, 256, 512])));
        }
        match r.below(10) {
            0 => options.push("method interval".into()),
            1 => options.push(format!("method taylor(order {})", 2 + r.below(3))),
            2 => options.push(format!("method bernstein(degree {})", 2 + r.below(2))),
            _ => {}
        }
        // A method of its own for some of the planner's networks, drawn from a generator of
        // its own so that every other draw (and so the rest of the spec) stays as it was.
        let mut own = Rng::new(self.seed ^ 0x6d65_7468 ^ ((p as u64) << 8 | s as u64));
        let nets = self.planner_nets(p);
        if !nets.is_empty() && own.chance(0.35) {
            let mut named = vec![own.pick(&nets).clone()];
            let other = own.pick(&nets).clone();
            if !named.contains(&other) {
                named.push(other);
            }
            let m = match own.below(3) {
                0 => "interval".to_string(),
                1 => format!("taylor(order {})", 2 + own.below(3)),
                _ => format!("bernstein(degree {})", 2 + own.below(2)),
            };
            options.push(format!("method {m} for {}", named.join(", ")));
        }
        if r.chance(0.15) {
            options.push(format!("partition {}", r.pick(&["0.5", "0.25", "auto"])));
        }
        if r.chance(0.2) {
            options.push("time limit 30 s".into());
        }
        let trigger = if matches!(self.planners[p].body, Body::Hier { .. }) && r.chance(0.2) {
            Some(match r.below(3) {
                0 => Trigger::Once,
                1 if !self.scenarios[s].updates.is_empty() => Trigger::OnUpdate,
                _ => Trigger::Every(1 + r.int(0, 1)),
            })
        } else {
            None
        };
        Verify { planner: p, scenario: s, options, trigger, expect: None }
    }

    /// The networks planner `p` calls, in the order of `nets`.
    fn planner_nets(&self, p: usize) -> Vec<String> {
        let mut texts: Vec<String> = Vec::new();
        match &self.planners[p].body {
            Body::Single(assigns) => texts.extend(assigns.iter().map(|(_, e)| super::expr::text(e))),
            Body::Hier { source, select, modes } => {
                match source {
                    Source::Net(n, _) => texts.push(format!("{n}(")),
                    Source::Switch(nets, _, _) => texts.extend(nets.iter().map(|n| format!("{n}("))),
                    Source::Rule(_) | Source::Bare => {}
                }
                if let Select::Rules(rules) = select {
                    texts.extend(rules.iter().filter_map(|(_, c)| c.as_ref().map(super::expr::cond_text)));
                }
                for (_, assigns) in modes {
                    texts.extend(assigns.iter().map(|(_, e)| super::expr::text(e)));
                }
            }
        }
        // A call prints as `name(`, and `n1(` never occurs inside `n11(`.
        self.nets
            .iter()
            .map(|(n, _)| n.clone())
            .filter(|n| texts.iter().any(|t| t.contains(&format!("{n}("))))
            .collect()
    }

    fn trigger_text(&self, t: &Trigger) -> String {
        match t {
            Trigger::Once => "trigger once".into(),
            Trigger::Every(k) => format!("trigger every {} s", secs(k * self.period)),
            Trigger::OnUpdate => "trigger on update".into(),
        }
    }

    /// The spec's text (with the sets placed so far).
    pub fn render(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "// generated by tests/differential, seed {}", self.seed);
        for (c, v) in &self.consts {
            let _ = writeln!(s, "const {c} = {v}");
        }
        let _ = writeln!(s, "system P {{");
        for st in &self.states {
            let _ = writeln!(s, "    state {st}");
        }
        for (u, b) in &self.inputs {
            match b {
                Some((lo, hi)) => {
                    let _ = writeln!(s, "    input {u} in [{lo}, {hi}]");
                }
                None => {
                    let _ = writeln!(s, "    input {u}");
                }
            }
        }
        if let Some((lo, hi)) = &self.param {
            let _ = writeln!(s, "    param k in [{lo}, {hi}]");
        }
        for (st, e) in self.states.iter().zip(&self.der) {
            let _ = writeln!(s, "    der {st} = {}", super::expr::text(e));
        }
        let _ = writeln!(s, "}}\n");
        for (n, _) in &self.nets {
            let _ = writeln!(s, "network {n} = \"{n}.json\"");
        }
        for p in &self.planners {
            let _ = writeln!(s, "\nplanner {} for P {{", p.name);
            let _ = writeln!(s, "    every {} s", secs(self.period));
            if let Some(t) = &p.trigger {
                let _ = writeln!(s, "    {}", self.trigger_text(t));
            }
            match &p.body {
                Body::Single(assigns) => {
                    for (v, e) in assigns {
                        let _ = writeln!(s, "    {v} = {}", super::expr::text(e));
                    }
                }
                Body::Hier { source, select, modes } => {
                    let args = |a: &[E]| a.iter().map(super::expr::text).collect::<Vec<_>>().join(", ");
                    let head = match source {
                        Source::Net(n, a) => format!("{n}({})", args(a)),
                        Source::Switch(nets, index, a) => {
                            format!("[{}][{}]({})", nets.join(", "), super::expr::text(index), args(a))
                        }
                        Source::Rule(a) => format!("rule({})", args(a)),
                        Source::Bare => String::new(),
                    };
                    let sel = match select {
                        Select::Argmax(names) => format!("argmax {{ {} }}", names.join(", ")),
                        Select::Rules(rules) => {
                            let rs: Vec<String> = rules
                                .iter()
                                .map(|(m, c)| match c {
                                    Some(c) => format!("        {m} if {}", super::expr::cond_text(c)),
                                    None => format!("        {m} otherwise"),
                                })
                                .collect();
                            format!("{{\n{}\n    }}", rs.join("\n"))
                        }
                    };
                    let sep = if head.is_empty() { "" } else { " " };
                    let _ = writeln!(s, "    behavior{sep}{head} {sel}");
                    for (m, assigns) in modes {
                        let body: Vec<String> =
                            assigns.iter().map(|(v, e)| format!("{v} = {}", super::expr::text(e))).collect();
                        let _ = writeln!(s, "    mode {m} {{ {} }}", body.join("; "));
                    }
                }
            }
            let _ = writeln!(s, "}}");
        }
        for sc in &self.scenarios {
            let _ = writeln!(s, "\nscenario {} for P {{", sc.name);
            let init: Vec<String> = sc
                .initial
                .iter()
                .map(|(st, i)| match i {
                    Init::In(lo, hi) => format!("{st} in [{lo}, {hi}]"),
                    Init::Eq(v) => format!("{st} = {v}"),
                })
                .collect();
            let _ = writeln!(s, "    initial {{ {} }}", init.join("; "));
            for u in &sc.updates {
                let body: Vec<String> =
                    u.assigns.iter().map(|(v, e)| format!("{v} = {}", super::expr::text(e))).collect();
                let _ = writeln!(s, "    at {} = {} {{ {} }}", u.clock, secs(u.time), body.join("; "));
            }
            for set in &sc.sets {
                let cs: Vec<String> = set.constraints.iter().map(cmp_text).collect();
                let at = set.step.map(|k| format!(" at {} s", secs(k as i64 * self.period))).unwrap_or_default();
                let _ = writeln!(s, "    {} {} {{ {} }}{at}", set.kind, set.name, cs.join("; "));
            }
            let _ = writeln!(s, "    horizon {} s", secs(sc.steps as i64 * self.period));
            for w in &sc.windows {
                let cs: Vec<String> = w.avoid.iter().map(cmp_text).collect();
                let _ = writeln!(
                    s,
                    "    window {} over {} in [{}, {}] avoiding {{ {} }}",
                    w.name,
                    w.state,
                    w.lo,
                    w.hi,
                    cs.join("; ")
                );
            }
            let _ = writeln!(s, "}}");
        }
        let _ = writeln!(s);
        for v in &self.verifies {
            let mut opts = v.options.clone();
            if let Some(e) = &v.expect {
                opts.insert(0, e.clone());
            }
            if let Some(t) = &v.trigger {
                opts.push(self.trigger_text(t));
            }
            let _ = writeln!(
                s,
                "verify {} on {} {{ {} }}",
                self.planners[v.planner].name,
                self.scenarios[v.scenario].name,
                opts.join("; ")
            );
        }
        s
    }

    /// Every file of the spec: `spec.hnn` and the networks, relative to one folder.
    pub fn files(&self) -> Vec<(String, String)> {
        let mut out = vec![("spec.hnn".to_string(), self.render())];
        for (n, net) in &self.nets {
            out.push((format!("{n}.json"), net.to_json()));
        }
        out
    }

    /// Places the sets from where the probe's trajectories went.
    pub fn finish(&mut self, probe: &Probe) {
        let mut r = self.rng.clone();
        for s in 0..self.scenarios.len() {
            let pts = probe.points.get(s).cloned().unwrap_or_default();
            let steps = probe.at_steps.get(s).cloned().unwrap_or_default();
            if pts.is_empty() {
                continue;
            }
            let mut sets = Vec::new();
            let n_unsafe = *r.pick(&[0, 1, 1, 1, 2]);
            for k in 0..n_unsafe {
                sets.push(self.unsafe_set(&mut r, &pts, format!("bad{k}")));
            }
            if r.chance(0.2) {
                let (l, lo, hi) = self.functional(&mut r, &pts);
                let q = lo + r.range(0.55, 0.95) * (hi - lo);
                let c = Cmp { not: false, operands: vec![l, signed(&dec3(q))], ops: vec![">="] };
                sets.push(SetItem { kind: "goal", name: "done".into(), constraints: vec![c], step: None });
            }
            if r.chance(0.3) && !steps.is_empty() {
                let k = 1 + r.below(self.scenarios[s].steps);
                if let Some(at) = steps.get(k).filter(|a| !a.is_empty()) {
                    let (l, lo, hi) = self.functional(&mut r, at);
                    let spread = (hi - lo).max(0.02);
                    let (a, b) = if r.chance(0.6) {
                        (lo - r.range(0.05, 0.4) * spread, hi + r.range(0.05, 0.4) * spread)
                    } else {
                        (lo + r.range(0.05, 0.5) * spread, hi + r.range(0.0, 0.2) * spread)
                    };
                    let c = Cmp {
                        not: false,
                        operands: vec![signed(&dec3(a)), l, signed(&dec3(b))],
                        ops: vec!["<=", "<="],
                    };
                    sets.push(SetItem { kind: "reach", name: "r0".into(), constraints: vec![c], step: Some(k) });
                }
            }
            if r.chance(0.25) {
                let by = 1.min(sets.len());
                sets.rotate_left(by);
            }
            self.scenarios[s].sets = sets;
            if r.chance(0.25) {
                let w = self.window(&mut r, &pts);
                let avoid_hits: Vec<f64> = pts
                    .iter()
                    .filter(|p| {
                        w.avoid.iter().all(|c| super::expr::holds(&Cond(vec![vec![c.clone()]]), &PointEnv(self, p)))
                    })
                    .map(|p| p[self.index_text(&w.state)])
                    .collect();
                let (lo, hi): (f64, f64) = (w.lo.parse().unwrap_or(0.0), w.hi.parse().unwrap_or(1.0));
                self.scenarios[s].windows.push(w);
                for v in self.verifies.iter_mut().filter(|v| v.scenario == s) {
                    if r.chance(0.45) {
                        if let Some((a, b)) = free_part(lo, hi, &avoid_hits) {
                            v.expect = Some(format!("expect window [{}, {}]", dec3(a), dec3(b)));
                        }
                    } else if r.chance(0.15) {
                        v.expect = Some("expect no window".into());
                    }
                }
            } else {
                for v in self.verifies.iter_mut().filter(|v| v.scenario == s) {
                    if r.chance(0.3) {
                        v.expect = Some(r.pick(&["expect safe", "expect unsafe", "expect unknown"]).to_string());
                    }
                }
            }
        }
    }

    /// A random linear functional of the continuous states and its range over `pts`.
    fn functional(&self, r: &mut Rng, pts: &[Vec<f64>]) -> (E, f64, f64) {
        let x = r.pick(&self.cont).clone();
        let mut terms = vec![(r.pick(&["1", "1", "-1", "0.5", "2"]).to_string(), var(&x))];
        if self.cont.len() > 1 && r.chance(0.35) {
            let y = self.cont.iter().find(|y| **y != x).cloned().unwrap_or_default();
            terms.push((r.pick(&["1", "-1", "0.5", "-0.3"]).to_string(), var(&y)));
        }
        let e = sum(terms);
        let vals: Vec<f64> = pts.iter().map(|p| super::expr::eval(&e, &PointEnv(self, p))).collect();
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (e, lo, hi)
    }

    fn unsafe_set(&self, r: &mut Rng, pts: &[Vec<f64>], name: String) -> SetItem {
        let (l, lo, hi) = self.functional(r, pts);
        let spread = (hi - lo).max(0.05);
        // Mostly beyond the probe's range (likely SAFE), sometimes inside (likely UNSAFE).
        let outside = r.chance(0.65);
        let f = if outside { r.range(0.03, 0.5) } else { -r.range(0.02, 0.4) };
        let strict = r.chance(0.3);
        let constraints = match r.below(5) {
            0 => vec![Cmp {
                not: false,
                operands: vec![l, signed(&dec3(lo - f * spread))],
                ops: vec![if strict { "<" } else { "<=" }],
            }],
            1 => {
                // A band `a <= L <= b`, beside the range or across its edge.
                let a = hi + f * spread;
                let b = a + r.range(0.05, 0.5) * spread;
                vec![Cmp { not: false, operands: vec![signed(&dec3(a)), l, signed(&dec3(b))], ops: vec!["<=", "<="] }]
            }
            2 => {
                // `abs(L - c) <= w` around a point beside the range or inside it.
                let c = if outside { hi + (f + 0.3) * spread } else { lo + r.range(0.2, 0.8) * spread };
                let w = r.range(0.05, 0.25) * spread;
                let arg = bin('-', l, signed(&dec3(c)));
                vec![Cmp {
                    not: false,
                    operands: vec![E::Call("abs", vec![arg]), num(dec3(w.max(0.001)))],
                    ops: vec!["<="],
                }]
            }
            3 if !self.clocks.is_empty() || !self.discrete.is_empty() => {
                // Above on L while a clock (or a discrete state) is past a value.
                let s: String = if !self.clocks.is_empty() && (self.discrete.is_empty() || r.chance(0.7)) {
                    self.clocks[0].0.clone()
                } else {
                    r.pick(&self.discrete).clone()
                };
                let i = self.index(&s);
                let lo2 = pts.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min);
                let hi2 = pts.iter().map(|p| p[i]).fold(f64::NEG_INFINITY, f64::max);
                vec![
                    Cmp { not: false, operands: vec![l, signed(&dec3(hi + f * spread))], ops: vec![">="] },
                    Cmp {
                        not: false,
                        operands: vec![var(&s), signed(&dec3(lo2 + r.range(0.2, 0.8) * (hi2 - lo2)))],
                        ops: vec![">="],
                    },
                ]
            }
            4 if self.cont.len() > 1 => {
                // Two constraints: above on L, and a half-space on another functional.
                let (l2, lo2, hi2) = self.functional(r, pts);
                vec![
                    Cmp { not: false, operands: vec![l, signed(&dec3(hi + f * spread))], ops: vec![">="] },
                    Cmp {
                        not: false,
                        operands: vec![l2, signed(&dec3(lo2 + r.range(0.3, 1.2) * (hi2 - lo2)))],
                        ops: vec!["<="],
                    },
                ]
            }
            _ => {
                let bound = signed(&dec3(hi + f * spread));
                let bound = match &self.param {
                    // A parameter in a set stands for its whole range.
                    Some(_) if r.chance(0.2) => bin('+', bound, bin('-', var("k"), var("k"))),
                    _ => bound,
                };
                vec![Cmp { not: false, operands: vec![l, bound], ops: vec![if strict { ">" } else { ">=" }] }]
            }
        };
        SetItem { kind: "unsafe", name, constraints, step: None }
    }

    fn window(&self, r: &mut Rng, pts: &[Vec<f64>]) -> Window {
        let x = r.pick(&self.cont).clone();
        let i = self.index_text(&x);
        let lo = pts.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(|p| p[i]).fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.1 * (hi - lo).max(0.1);
        let (l, llo, lhi) = self.functional(r, pts);
        let spread = (lhi - llo).max(0.05);
        let c = llo + r.range(0.1, 0.9) * spread;
        let avoid = if r.chance(0.5) {
            let w = r.range(0.05, 0.3) * spread;
            vec![Cmp {
                not: false,
                operands: vec![E::Call("abs", vec![bin('-', l, signed(&dec3(c)))]), num(dec3(w.max(0.001)))],
                ops: vec!["<="],
            }]
        } else {
            vec![Cmp { not: false, operands: vec![l, signed(&dec3(c))], ops: vec![">="] }]
        };
        Window { name: "W".into(), state: x, lo: dec3(lo - pad), hi: dec3(hi + pad), avoid }
    }
}

/// The middle half of the largest gap between the probe's hits in `[lo, hi]`.
fn free_part(lo: f64, hi: f64, hits: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = hits.iter().copied().filter(|h| (lo..=hi).contains(h)).collect();
    v.push(lo);
    v.push(hi);
    v.sort_by(f64::total_cmp);
    let (a, b) = v.windows(2).map(|w| (w[0], w[1])).max_by(|p, q| (p.1 - p.0).total_cmp(&(q.1 - q.0)))?;
    let w = b - a;
    (w > 0.05 * (hi - lo) && w > 0.01).then_some((a + 0.25 * w, b - 0.25 * w))
}

fn cmp_text(c: &Cmp) -> String {
    super::expr::cond_text(&Cond(vec![vec![c.clone()]]))
}

/// Names of a draft's states at a point (plan order); the parameter `k` at its midpoint.
struct PointEnv<'a>(&'a Draft, &'a [f64]);

impl super::expr::Env for PointEnv<'_> {
    fn var(&self, name: &str) -> f64 {
        if name == "k" {
            return self
                .0
                .param
                .as_ref()
                .map_or(1.0, |(a, b)| 0.5 * (a.parse::<f64>().unwrap_or(1.0) + b.parse::<f64>().unwrap_or(1.0)));
        }
        self.1.get(self.0.index(name)).copied().unwrap_or(f64::NAN)
    }
    fn net(&self, _: &str, _: &[f64]) -> Vec<f64> {
        Vec::new()
    }
    fn out(&self, _: &str, _: usize) -> f64 {
        f64::NAN
    }
}
