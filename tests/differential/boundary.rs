//! Specs whose exact answer sits on a set's boundary, decided by exact decimal arithmetic
//! instead of simulation: the tolerance of the simulated checks cannot see an engine that
//! reads a decimal (`0.3`, a saturation bound, a parameter's end, a period, an update) as
//! the nearest double, but these can.
//!
//! Each spec has one state `x` that grows (or falls) at a constant decimal rate `c` from
//! a decimal start `a`, perhaps with a decimal jump `d` at a control step; its extreme over
//! the horizon `T` is exactly `a + c T + d`, computed here in integers. The unsafe set is
//! closed at that value (`x >= v`): the exact trajectory touches it, so SAFE would be
//! wrong. Or it is open (`x > v`): the exact trajectory stays out, so UNSAFE would be
//! wrong. The rate comes from a literal, a folded product, a named constant, a saturated
//! input's decimal bound, a parameter's decimal end or a discrete state's decimal value.

use super::generate::dec_text;
use super::rng::Rng;
use std::fmt::Write as _;

/// What the engine must not answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Forbidden {
    Safe,
    Unsafe,
}

pub struct Case {
    pub text: String,
    pub forbidden: Forbidden,
    /// How the rate was written, for messages.
    pub how: &'static str,
}

/// Decimal literal of `v` ten-thousandths.
fn d4(v: i64) -> String {
    dec_text(v, 4)
}

pub fn case(seed: u64) -> Case {
    let mut r = Rng::new(seed);
    // Rate c in hundredths (non-zero), start a in hundredths, period p in hundredths.
    let up = r.chance(0.5);
    let mag = *r.pick(&[1i64, 3, 7, 13, 30, 45]);
    let c = if up { mag } else { -mag };
    let a = r.int(-50, 50);
    let p = *r.pick(&[10i64, 20, 30, 25]);
    let steps = 1 + r.below(4) as i64;
    let jump = r.chance(0.3).then(|| (r.int(1, 30) * if up { 1 } else { -1 }, r.int(0, steps - 1)));
    let rate = |h: i64| dec_text(h, 2);
    let (der, system_extra, planner, how) = match r.below(6) {
        0 => (rate(c), String::new(), "u = 0 * x".to_string(), "a decimal literal"),
        1 => {
            // c = (c / 10) * ... as a folded product of two decimals: c/100 = (c/10) * 0.1.
            (format!("{} * 0.1", dec_text(c, 1)), String::new(), "u = 0 * x".to_string(), "a folded product")
        }
        2 => ("gain".to_string(), String::new(), "u = 0 * x".to_string(), "a named constant"),
        3 => {
            // A saturated input: the planner asks for far more than the bound.
            let (lo, hi) = if up { (rate(-mag - 20), rate(c)) } else { (rate(c), rate(mag + 20)) };
            (
                "v".to_string(),
                format!("    input v in [{lo}, {hi}]\n"),
                format!("v = {}", if up { "50" } else { "-50" }),
                "a saturation bound",
            )
        }
        4 => {
            // A parameter whose extreme end is the rate.
            let (lo, hi) = if up { (rate(c - 5), rate(c)) } else { (rate(c), rate(c + 5)) };
            ("k".to_string(), format!("    param k in [{lo}, {hi}]\n"), "u = 0 * x".to_string(), "a parameter's end")
        }
        _ => ("g".to_string(), String::new(), "u = 0 * x".to_string(), "a discrete state's value"),
    };
    let uses_input_u = how != "a saturation bound";
    let horizon = steps * p;
    // Exact extreme in ten-thousandths: a*100 + c*T + d*100.
    let extreme = a * 100 + c * horizon + jump.map_or(0, |j| j.0 * 100);
    let closed = r.chance(0.6);
    let op = match (up, closed) {
        (true, true) => ">=",
        (true, false) => ">",
        (false, true) => "<=",
        (false, false) => "<",
    };
    let mut s = String::new();
    let _ = writeln!(s, "// boundary case, seed {seed}: the rate is {how}");
    if how == "a named constant" {
        let _ = writeln!(s, "const gain = {}", rate(c));
    }
    let _ = writeln!(s, "system P {{\n    state x\n    state t\n    state g");
    if uses_input_u {
        let _ = writeln!(s, "    input u in [-1, 1]");
    }
    s.push_str(&system_extra);
    let _ = writeln!(s, "    der x = {der}\n    der t = 1\n    der g = 0\n}}");
    let _ = writeln!(s, "planner C for P {{\n    every {} s\n    {planner}\n}}", dec_text(p, 2));
    let _ = writeln!(s, "scenario S for P {{");
    let (lo, hi) = if up { (a - r.int(0, 20), a) } else { (a, a + r.int(0, 20)) };
    let init_x = if lo == hi || r.chance(0.4) {
        format!("x = {}", dec_text(a, 2))
    } else {
        format!("x in [{}, {}]", dec_text(lo, 2), dec_text(hi, 2))
    };
    let _ = writeln!(s, "    initial {{ {init_x}; t = 0; g = {} }}", rate(c));
    if let Some((d, k)) = jump {
        let _ = writeln!(s, "    at t = {} {{ x = x + {} }}", dec_text(k * p, 2), dec_text(d, 2));
    }
    let _ = writeln!(s, "    unsafe edge {{ x {op} {} }}", d4(extreme));
    let _ = writeln!(s, "    horizon {} s\n}}", dec_text(horizon, 2));
    let _ = writeln!(s, "verify C on S {{ samples 64 }}");
    Case { text: s, forbidden: if closed { Forbidden::Safe } else { Forbidden::Unsafe }, how }
}
