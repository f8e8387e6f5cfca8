//! Constant folding with outward rounding: every result interval holds the exact real
//! value of what the source wrote.
//!
//! Why here and not in `numeric`: the checker must fold constants (set bounds, periods,
//! horizons) before any engine exists, and a plan must never claim a tighter set than the
//! source wrote. Basic operations are IEEE round-to-nearest; the exact rounding error is
//! recovered (two-sum, fused multiply-add residuals) and the bound moves one ulp towards
//! it, so exact results stay exact. Transcendental functions of constants use the
//! platform's maths library widened by [`TRANSCENDENTAL_ULPS`] ulps each way.

use super::model::{BinOp, Bounds, Func};

/// Ulps each way added around `sin`, `cos`, `exp`, `tanh` of a constant. Platform maths
/// libraries are accurate to within 1 ulp on these; 4 leaves a wide margin.
pub const TRANSCENDENTAL_ULPS: u32 = 4;

fn down(x: f64) -> f64 {
    if x.is_finite() { x.next_down() } else { x }
}

fn up(x: f64) -> f64 {
    if x.is_finite() { x.next_up() } else { x }
}

fn widen(lo: f64, hi: f64, ulps: u32) -> Bounds {
    let (mut lo, mut hi) = (lo, hi);
    for _ in 0..ulps {
        lo = down(lo);
        hi = up(hi);
    }
    Bounds { lo, hi }
}

/// The tightest interval holding the exact value of decimal literal `text` (unsigned, as
/// the grammar reads it), whose round-to-nearest value is `value`: the point itself when
/// it is exact, else `value` and its neighbour on the side of the exact decimal.
pub fn decimal(text: &str, value: f64) -> Bounds {
    let (Some(exact), Some(binary)) = (normalise(text), normalise(&format!("{:.800e}", value.abs()))) else {
        return widen(value, value, 1);
    };
    match compare(&exact, &binary) {
        std::cmp::Ordering::Equal => Bounds::point(value),
        std::cmp::Ordering::Greater => Bounds { lo: value, hi: up(value) },
        std::cmp::Ordering::Less => Bounds { lo: down(value), hi: value },
    }
}

/// Orders two non-negative normalised decimals.
fn compare(a: &(String, i64), b: &(String, i64)) -> std::cmp::Ordering {
    match (a.0.is_empty(), b.0.is_empty()) {
        (true, true) => return std::cmp::Ordering::Equal,
        (true, false) => return std::cmp::Ordering::Less,
        (false, true) => return std::cmp::Ordering::Greater,
        _ => {}
    }
    // Leading digits are non-zero, so the exponent decides first, then the digits.
    a.1.cmp(&b.1).then_with(|| {
        let n = a.0.len().max(b.0.len());
        let pad = |s: &str| format!("{s:0<n$}");
        pad(&a.0).cmp(&pad(&b.0))
    })
}

/// `(significant digits, exponent of the first digit)` of a decimal, zeros trimmed.
fn normalise(text: &str) -> Option<(String, i64)> {
    let lower = text.to_ascii_lowercase();
    let (mantissa, exp) = match lower.split_once('e') {
        Some((m, e)) => (m.to_string(), e.parse::<i64>().ok()?),
        None => (lower, 0),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((&mantissa, ""));
    let digits = format!("{int}{frac}");
    let lead = digits.len() - digits.trim_start_matches('0').len();
    let trimmed = digits.trim_start_matches('0').trim_end_matches('0');
    if trimmed.is_empty() {
        return Some((String::new(), 0));
    }
    let point = int.len() as i64 + exp;
    Some((trimmed.to_string(), point - lead as i64))
}

pub fn neg(a: Bounds) -> Bounds {
    Bounds { lo: -a.hi, hi: -a.lo }
}

pub fn bin(op: BinOp, a: Bounds, b: Bounds) -> Option<Bounds> {
    let r = match op {
        BinOp::Add => Bounds { lo: add(a.lo, b.lo).0, hi: add(a.hi, b.hi).1 },
        BinOp::Sub => Bounds { lo: add(a.lo, -b.hi).0, hi: add(a.hi, -b.lo).1 },
        BinOp::Mul => hull(&[mul(a.lo, b.lo), mul(a.lo, b.hi), mul(a.hi, b.lo), mul(a.hi, b.hi)]),
        BinOp::Div => {
            if b.lo <= 0.0 && b.hi >= 0.0 {
                return None;
            }
            hull(&[div(a.lo, b.lo), div(a.lo, b.hi), div(a.hi, b.lo), div(a.hi, b.hi)])
        }
    };
    (r.lo.is_finite() && r.hi.is_finite()).then_some(r)
}

/// The rounded result `r` and the sign of the exact error `exact - r`, as a bracket:
/// `(r, r)` when exact, else one ulp towards the error.
fn bracket(r: f64, err: f64) -> (f64, f64) {
    if err > 0.0 {
        (r, up(r))
    } else if err < 0.0 {
        (down(r), r)
    } else {
        (r, r)
    }
}

/// `a + b` bracketed; the error is exact (Knuth's two-sum) unless the sum overflows.
fn add(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    bracket(s, err)
}

/// `a * b` bracketed; the residual from a fused multiply-add is exact unless the product
/// is subnormal, where both neighbours are taken.
fn mul(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    if p != 0.0 && p.abs() < f64::MIN_POSITIVE || p == 0.0 && a != 0.0 && b != 0.0 {
        return (down(p), up(p));
    }
    bracket(p, a.mul_add(b, -p))
}

/// `a / b` bracketed, from the exact residual `a - q*b`, whose sign (with b's) is the
/// error's.
fn div(a: f64, b: f64) -> (f64, f64) {
    let q = a / b;
    if q != 0.0 && q.abs() < f64::MIN_POSITIVE || q == 0.0 && a != 0.0 {
        return (down(q), up(q));
    }
    let residual = (-q).mul_add(b, a);
    bracket(q, if b > 0.0 { residual } else { -residual })
}

fn hull(v: &[(f64, f64)]) -> Bounds {
    let lo = v.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let hi = v.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    Bounds { lo, hi }
}

/// `a ^ k` for a whole number `k`, by repeated multiplication (each step outward).
pub fn powi(a: Bounds, k: i32) -> Option<Bounds> {
    if k < 0 {
        return bin(BinOp::Div, Bounds::point(1.0), powi(a, -k)?);
    }
    let mut r = Bounds::point(1.0);
    for _ in 0..k {
        r = bin(BinOp::Mul, r, a)?;
    }
    if k % 2 == 0 && k > 0 && r.lo < 0.0 {
        r.lo = 0.0;
    }
    Some(r)
}

/// `sqrt(a)` bracketed from the residual `a - r*r`.
#[allow(clippy::disallowed_methods)]
fn sqrt(a: f64) -> (f64, f64) {
    let r = a.sqrt();
    bracket(r, (-r).mul_add(r, a))
}

/// A built-in function of constant arguments; `None` when undefined or not finite.
#[allow(clippy::disallowed_methods)] // the one place constants meet the maths library
pub fn call(f: Func, args: &[Bounds]) -> Option<Bounds> {
    let a = *args.first()?;
    let r = match f {
        Func::Abs => {
            if a.lo >= 0.0 {
                a
            } else if a.hi <= 0.0 {
                neg(a)
            } else {
                Bounds { lo: 0.0, hi: a.hi.max(-a.lo) }
            }
        }
        // `min`, `max` and `clamp(x, lo, hi) = min(max(x, lo), hi)` are non-decreasing in
        // every argument: the least result is at the arguments' lower ends, the greatest
        // at their upper ends.
        Func::Min => args.iter().copied().reduce(|x, y| Bounds { lo: x.lo.min(y.lo), hi: x.hi.min(y.hi) })?,
        Func::Max => args.iter().copied().reduce(|x, y| Bounds { lo: x.lo.max(y.lo), hi: x.hi.max(y.hi) })?,
        Func::Clamp => {
            let (lo, hi) = (*args.get(1)?, *args.get(2)?);
            Bounds { lo: a.lo.max(lo.lo).min(hi.lo), hi: a.hi.max(lo.hi).min(hi.hi) }
        }
        Func::Sqrt => {
            if a.lo < 0.0 {
                return None;
            }
            let (lo, hi) = (sqrt(a.lo).0, sqrt(a.hi).1);
            Bounds { lo: lo.max(0.0), hi }
        }
        Func::Exp => {
            let w = widen(a.lo.exp(), a.hi.exp(), TRANSCENDENTAL_ULPS);
            Bounds { lo: w.lo.max(0.0), hi: w.hi }
        }
        Func::Tanh => {
            let w = widen(a.lo.tanh(), a.hi.tanh(), TRANSCENDENTAL_ULPS);
            Bounds { lo: w.lo.max(-1.0), hi: w.hi.min(1.0) }
        }
        Func::Sin | Func::Cos => {
            // Constants are points or nearly so: enclose the endpoints, and when the
            // interval is wide enough to hold an extremum, take [-1, 1].
            if a.hi - a.lo >= 1e-3 {
                Bounds { lo: -1.0, hi: 1.0 }
            } else {
                let g = |x: f64| if f == Func::Sin { x.sin() } else { x.cos() };
                let (p, q) = (g(a.lo), g(a.hi));
                let w = widen(p.min(q), p.max(q), TRANSCENDENTAL_ULPS);
                // Within 1e-3 an extremum adds at most (1e-3)^2/2 to the range.
                Bounds { lo: (w.lo - 1e-6).max(-1.0), hi: (w.hi + 1e-6).min(1.0) }
            }
        }
    };
    (r.lo.is_finite() && r.hi.is_finite()).then_some(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_decimals_stay_points() {
        for (t, v) in [("12", 12.0), ("0.5", 0.5), ("64.25", 64.25), ("1e3", 1000.0), ("0.125", 0.125)] {
            assert!(decimal(t, v).is_point(), "{t}");
        }
    }

    #[test]
    fn inexact_decimals_are_enclosed_by_one_ulp() {
        // 0.1 rounds up to 0.1000000000000000055..., 0.3 down to 0.2999999999999999888...
        assert_eq!(decimal("0.1", 0.1), Bounds { lo: 0.1f64.next_down(), hi: 0.1 });
        assert_eq!(decimal("0.3", 0.3), Bounds { lo: 0.3, hi: 0.3f64.next_up() });
        for (t, v) in [("64.35", 64.35), ("1e-3", 1e-3), ("19.75e-1", 1.975), ("0.33", 0.33)] {
            let b = decimal(t, v);
            assert!(b.hi == b.lo.next_up() && (b.lo == v || b.hi == v), "{t}");
        }
    }

    #[test]
    fn arithmetic_is_outward() {
        let tenth = decimal("0.1", 0.1);
        let three = bin(BinOp::Mul, tenth, Bounds::point(3.0)).unwrap_or(Bounds::point(0.0));
        assert!(three.lo <= 0.3 && 0.3 <= three.hi);
        // Exact operations stay exact; inexact ones are one ulp wide.
        assert_eq!(bin(BinOp::Sub, Bounds::point(1.0), Bounds::point(0.0)), Some(Bounds::point(1.0)));
        assert_eq!(bin(BinOp::Div, Bounds::point(1.0), Bounds::point(4.0)), Some(Bounds::point(0.25)));
        let third = bin(BinOp::Div, Bounds::point(1.0), Bounds::point(3.0)).unwrap_or(Bounds::point(0.0));
        assert_eq!(third.hi, third.lo.next_up());
        let sum = bin(BinOp::Add, Bounds::point(1.0), Bounds::point(1e-17)).unwrap_or(Bounds::point(0.0));
        assert!(sum.lo == 1.0 && sum.hi == 1.0f64.next_up());
        assert!(bin(BinOp::Div, Bounds::point(1.0), Bounds { lo: -1.0, hi: 1.0 }).is_none());
        assert_eq!(powi(Bounds { lo: -2.0, hi: 1.0 }, 2).map(|b| b.lo), Some(0.0));
    }

    /// `call(f, args)` holds the exact value of `f` at the exact decimals `texts`.
    fn holds_exact(f: Func, texts: &[&str]) -> bool {
        use super::super::exact::Exact;
        let parse = |t: &str| t.trim_start_matches('-').parse::<f64>().unwrap_or(f64::NAN);
        let arg = |t: &str| {
            let b = decimal(t.trim_start_matches('-'), parse(t));
            if t.starts_with('-') { neg(b) } else { b }
        };
        let exact = |t: &str| {
            let q = Exact::decimal(t.trim_start_matches('-'));
            if t.starts_with('-') { q.map(|q| q.neg()) } else { q }
        };
        let args: Vec<Bounds> = texts.iter().map(|t| arg(t)).collect();
        let qs: Option<Vec<Exact>> = texts.iter().map(|t| exact(t)).collect();
        let (Some(r), Some(qs)) = (call(f, &args), qs) else {
            return false;
        };
        let q = match (f, qs.as_slice()) {
            (Func::Clamp, [x, lo, hi]) => x.clamp_to(lo, hi),
            (Func::Min, _) => qs.iter().min().cloned().unwrap_or_else(Exact::zero),
            (Func::Max, _) => qs.iter().max().cloned().unwrap_or_else(Exact::zero),
            (Func::Abs, [x]) => x.abs(),
            _ => return false,
        };
        q.within(r)
    }

    #[test]
    fn clamp_min_max_hold_exact_decimal_bounds() {
        // 0.1 lies just below its double, 0.3 just above its: the result is the bound,
        // which only an enclosure of both readings holds.
        let tenth = decimal("0.1", 0.1);
        let c = call(Func::Clamp, &[Bounds::point(5.0), Bounds::point(0.0), tenth]);
        assert_eq!(c, Some(tenth));
        let c = call(Func::Clamp, &[Bounds::point(-5.0), decimal("0.3", 0.3), Bounds::point(1.0)]);
        assert_eq!(c, Some(decimal("0.3", 0.3)));
        for (f, args) in [
            (Func::Clamp, &["5", "0", "0.1"][..]),
            (Func::Clamp, &["-5", "0.3", "1"]),
            (Func::Clamp, &["0.7", "0.3", "0.7"]),
            (Func::Clamp, &["0.1", "0.1", "0.1"]),
            (Func::Clamp, &["-0.1", "-0.3", "0.3"]),
            (Func::Min, &["0.3", "0.1", "0.7", "64.35"]),
            (Func::Min, &["0.1", "0.1"]),
            (Func::Max, &["0.3", "-0.1", "0.7", "0.33"]),
            (Func::Max, &["0.7", "0.7"]),
            (Func::Abs, &["-0.1"]),
        ] {
            assert!(holds_exact(f, args), "{f:?}{args:?}");
        }
    }
}
