//! Numbers in human text (reasons, tables, summaries, figure titles): rounded to what the
//! analysis resolves instead of 17 digits. The JSON report keeps full precision.
//!
//! - a single value: to nearest, [`DIGITS`] significant digits;
//! - an enclosure (a time interval, a range that may be met): rounded outward, so the
//!   printed interval holds the true one; one quantum for both ends, taken from the larger
//!   magnitude with [`DIGITS`] digits, and up to [`MAX_DIGITS`] where the interval is
//!   narrow (until the printed width is at most twice the true one);
//! - a certified sub-interval (a safe window): rounded inward, so the printed interval
//!   claims no more than was certified;
//! - an end within [`NOISE`] (relative to the interval's magnitude) of the printed grid is
//!   taken as the grid point: that is floating-point noise of outward rounding, not a
//!   resolved difference (`[5.999999999999999, 6.000000000000001]` prints `6`);
//! - trailing zeros trimmed; plain notation for magnitudes in `[1e-4, 1e6)`, else `1.5e300`;
//!   an interval whose printed ends coincide prints once.
//!
//! Rounding works on the decimal digits of the double (`{:.16e}` holds 17 significant
//! digits), so huge and tiny magnitudes never overflow.

/// Significant digits of a value, and of the larger end of an interval.
pub const DIGITS: i32 = 4;
/// Most significant digits an interval gets where it is narrow.
pub const MAX_DIGITS: i32 = 6;
/// Relative distance to the printed grid below which an end is taken as the grid point.
pub const NOISE: f64 = 1e-12;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Down,
    Up,
    Nearest,
}

/// A decimal `sign * m * 10^p`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Decimal {
    negative: bool,
    m: u64,
    p: i32,
}

impl Decimal {
    fn to_f64(self) -> f64 {
        let s = format!("{}{}e{}", if self.negative { "-" } else { "" }, self.m, self.p);
        s.parse().unwrap_or(f64::NAN)
    }

    fn text(self) -> String {
        if self.m == 0 {
            return "0".into();
        }
        let (mut m, mut p) = (self.m, self.p);
        while m.is_multiple_of(10) {
            m /= 10;
            p += 1;
        }
        let digits = m.to_string();
        let n = digits.len() as i32;
        // Scientific exponent of the leading digit.
        let e = p + n - 1;
        let body = if (-4..6).contains(&e) {
            if p >= 0 {
                format!("{digits}{}", "0".repeat(p as usize))
            } else if -p < n {
                let (a, b) = digits.split_at((n + p) as usize);
                format!("{a}.{b}")
            } else {
                format!("0.{}{digits}", "0".repeat((-p - n) as usize))
            }
        } else {
            let (a, b) = digits.split_at(1);
            if b.is_empty() { format!("{a}e{e}") } else { format!("{a}.{b}e{e}") }
        };
        if self.negative { format!("-{body}") } else { body }
    }
}

/// The 17 significant digits and the scientific exponent of a finite, nonzero `|x|`.
fn digits17(x: f64) -> (Vec<u8>, i32) {
    let s = format!("{:.16e}", x.abs());
    let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let digits = mantissa.bytes().filter(u8::is_ascii_digit).map(|b| b - b'0').collect();
    (digits, exp.parse().unwrap_or(0))
}

/// The scientific exponent of a finite, nonzero `x` (`floor(log10 |x|)`).
fn exponent(x: f64) -> i32 {
    digits17(x).1
}

/// `x` rounded to a multiple of `10^k` in direction `mode` (finite `x`).
fn round_at(x: f64, k: i32, mode: Mode) -> Decimal {
    let negative = x < 0.0;
    if x == 0.0 {
        return Decimal { negative: false, m: 0, p: k };
    }
    // Directed rounding of the magnitude.
    let up = match (mode, negative) {
        (Mode::Nearest, _) => None,
        (Mode::Up, false) | (Mode::Down, true) => Some(true),
        _ => Some(false),
    };
    let (digits, e) = digits17(x);
    // Digits at places >= 10^k.
    let n = e - k + 1;
    let kept = n.clamp(0, digits.len() as i32) as usize;
    let mut m: u64 = digits[..kept].iter().fold(0, |m, d| m * 10 + u64::from(*d));
    let rest = &digits[kept..];
    let carry = match up {
        Some(true) => rest.iter().any(|d| *d != 0),
        Some(false) => false,
        // A value below half the quantum (n < 0) rounds to 0.
        None => n >= 0 && rest.first().is_some_and(|d| *d >= 5),
    };
    if carry {
        m += 1;
    }
    // Fewer than 17 digits were needed to reach 10^k: the kept ones end at a larger place.
    let p = if n > digits.len() as i32 { e - digits.len() as i32 + 1 } else { k };
    Decimal { negative: negative && m != 0, m, p }
}

/// `x` rounded at `10^k` in direction `mode`, or to nearest when that is within `tol` of it.
fn snapped(x: f64, k: i32, mode: Mode, tol: f64) -> Decimal {
    let near = round_at(x, k, Mode::Nearest);
    if (near.to_f64() - x).abs() <= tol { near } else { round_at(x, k, mode) }
}

fn special(x: f64) -> Option<String> {
    if x.is_nan() {
        Some("NaN".into())
    } else if x.is_infinite() {
        Some(if x > 0.0 { "inf" } else { "-inf" }.into())
    } else {
        None
    }
}

/// One value, to nearest with [`DIGITS`] significant digits.
pub fn value(x: f64) -> String {
    if let Some(s) = special(x) {
        return s;
    }
    if x == 0.0 {
        return "0".into();
    }
    round_at(x, exponent(x) - DIGITS + 1, Mode::Nearest).text()
}

/// A number the user wrote (a query's range): 15 significant digits, which reproduce any
/// literal of that length and drop the last digits of an outward-read decimal
/// (`0.09999999999999999` prints `0.1`).
pub fn written(x: f64) -> String {
    if let Some(s) = special(x) {
        return s;
    }
    if x == 0.0 {
        return "0".into();
    }
    round_at(x, exponent(x) - 14, Mode::Nearest).text()
}

/// Values, `[a, b, ...]`.
pub fn values(xs: &[f64]) -> String {
    format!("[{}]", xs.iter().map(|x| value(*x)).collect::<Vec<_>>().join(", "))
}

/// An interval's ends printed with the quantum of `digits` digits, in the given directions.
fn ends(lo: f64, hi: f64, digits: i32, modes: (Mode, Mode)) -> Option<(Decimal, Decimal, f64)> {
    let mag = lo.abs().max(hi.abs());
    if !mag.is_finite() || mag == 0.0 {
        return None;
    }
    let k = exponent(mag) - digits + 1;
    let tol = NOISE * mag;
    let (a, b) = (snapped(lo, k, modes.0, tol), snapped(hi, k, modes.1, tol));
    Some((a, b, b.to_f64() - a.to_f64()))
}

fn show(a: String, b: String) -> String {
    if a == b { a } else { format!("[{a}, {b}]") }
}

/// An end that is infinite or NaN prints as such; the other is rounded alone.
fn with_special(lo: f64, hi: f64, one: impl Fn(f64) -> String) -> Option<String> {
    match (special(lo), special(hi)) {
        (None, None) => None,
        (a, b) => Some(show(a.unwrap_or_else(|| one(lo)), b.unwrap_or_else(|| one(hi)))),
    }
}

/// An enclosure `[lo, hi]`, rounded outward (the printed interval holds it, up to
/// [`NOISE`]); printed once when the ends coincide.
pub fn outward(lo: f64, hi: f64) -> String {
    if let Some(s) = with_special(lo, hi, |x| {
        let d = if x == lo { Mode::Down } else { Mode::Up };
        if x == 0.0 { "0".into() } else { round_at(x, exponent(x) - DIGITS + 1, d).text() }
    }) {
        return s;
    }
    if lo == hi {
        return value(lo);
    }
    let width = hi - lo;
    let mut last = None;
    for d in DIGITS..=MAX_DIGITS {
        let Some((a, b, w)) = ends(lo, hi, d, (Mode::Down, Mode::Up)) else { return "0".into() };
        last = Some((a, b));
        if w <= 2.0 * width {
            break;
        }
    }
    last.map_or_else(|| "0".into(), |(a, b)| show(a.text(), b.text()))
}

/// A certified interval `[lo, hi]` (a safe window), rounded inward (the printed interval
/// lies inside it, up to [`NOISE`]); exact digits when no rounding keeps it non-empty.
pub fn inward(lo: f64, hi: f64) -> String {
    if let Some(s) = with_special(lo, hi, exact) {
        return s;
    }
    if lo == hi {
        return exact(lo);
    }
    let width = hi - lo;
    for d in DIGITS..=MAX_DIGITS {
        let Some((a, b, w)) = ends(lo, hi, d, (Mode::Up, Mode::Down)) else { return "0".into() };
        if w >= 0.0 && w >= width / 2.0 {
            return show(a.text(), b.text());
        }
    }
    show(exact(lo), exact(hi))
}

/// Certified intervals, `[a, b], [c, d]`.
pub fn inward_list(ws: &[[f64; 2]]) -> String {
    ws.iter().map(|w| inward(w[0], w[1])).collect::<Vec<_>>().join(", ")
}

/// Enclosures, `[a, b], [c, d]`.
pub fn outward_list(ws: &[[f64; 2]]) -> String {
    ws.iter().map(|w| outward(w[0], w[1])).collect::<Vec<_>>().join(", ")
}

/// A time interval in a sentence: `at t = 6 s` for a point, else `during t in [a, b] s`.
pub fn during(lo: f64, hi: f64) -> String {
    let s = outward(lo, hi);
    if s.starts_with('[') { format!("during t in {s} s") } else { format!("at t = {s} s") }
}

/// Every digit of `x` (the shortest that reads back), in the same notation.
fn exact(x: f64) -> String {
    if let Some(s) = special(x) {
        return s;
    }
    if x == 0.0 {
        return "0".into();
    }
    let s = format!("{:e}", x.abs());
    let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    let e: i32 = exp.parse().unwrap_or(0);
    let m: u64 = digits.parse().unwrap_or(0);
    Decimal { negative: x < 0.0, m, p: e - digits.len() as i32 + 1 }.text()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_to_nearest_and_trim() {
        assert_eq!(value(1.9833333333), "1.983");
        assert_eq!(value(0.5), "0.5");
        assert_eq!(value(150.0), "150");
        assert_eq!(value(2.0), "2");
        assert_eq!(value(-0.0), "0");
        assert_eq!(value(-1.23456), "-1.235");
        assert_eq!(value(99.996), "100");
        assert_eq!(value(0.00012346), "0.0001235");
        assert_eq!(values(&[0.5, 0.49999999999]), "[0.5, 0.5]");
    }

    #[test]
    fn written_numbers_read_as_written() {
        assert_eq!(written(80.0), "80");
        assert_eq!(written(0.1f64.next_down()), "0.1");
        assert_eq!(written(74.6953983602206), "74.6953983602206");
        assert_eq!(written(-1.5e-7), "-1.5e-7");
    }

    #[test]
    fn float_noise_around_a_short_decimal_is_one_point() {
        assert_eq!(outward(5.999999999999999, 6.000000000000001), "6");
        assert_eq!(during(5.999999999999999, 6.000000000000001), "at t = 6 s");
        assert_eq!(outward(1.4999999999999998, 2.0000000000000004), "[1.5, 2]");
        assert_eq!(during(1.4999999999999998, 2.0000000000000004), "during t in [1.5, 2] s");
        // A point that needs more digits prints once, to nearest.
        assert_eq!(outward(1.23456789, 1.23456789), "1.235");
    }

    #[test]
    fn enclosures_round_outward() {
        assert_eq!(outward(74.6953983602206, 150.0), "[74.6, 150]");
        assert_eq!(outward(0.0, 20.801823449999), "[0, 20.81]");
        assert_eq!(outward(-2.34567, 1.98765), "[-2.346, 1.988]");
        assert_eq!(outward(-2.5, -1.25), "[-2.5, -1.25]");
        // One quantum for both ends: a tiny end next to a large one is rounded with it.
        assert_eq!(outward(-1e-9, 3.0), "[-0.001, 3]");
        assert_eq!(outward(1e-20, 3.0), "[0, 3]");
        // Outward means the printed interval holds the true one.
        for (lo, hi) in [(0.123456, 0.98765), (-7.7777, -7.1111), (1.00012, 1.00034), (-3.3e-7, 2.2e-7)] {
            let s = outward(lo, hi);
            let inner = s.trim_matches(|c| c == '[' || c == ']');
            let (a, b) = inner.split_once(", ").unwrap_or((inner, inner));
            let (a, b): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            assert!(a <= lo && hi <= b, "{s} does not hold [{lo}, {hi}]");
        }
    }

    #[test]
    fn narrow_enclosures_get_more_digits() {
        assert_eq!(outward(1.00012, 1.00034), "[1.0001, 1.0004]");
        assert_eq!(outward(2.340011, 2.340019), "[2.34001, 2.34002]");
        // At most MAX_DIGITS: narrower still is printed wider, never cut.
        assert_eq!(outward(2.3400111, 2.3400112), "[2.34001, 2.34002]");
    }

    #[test]
    fn certified_windows_round_inward() {
        assert_eq!(inward(74.6953983602206, 150.0), "[74.7, 150]");
        assert_eq!(inward(0.0, 20.801823449999), "[0, 20.8]");
        assert_eq!(inward(70.26599121093751, 150.0), "[70.3, 150]");
        assert_eq!(inward(-2.34567, 1.98765), "[-2.345, 1.987]");
        // A window one double past a collected end: noise, the end is the decimal.
        assert_eq!(inward(24.5f64.next_up(), 60.0), "[24.5, 60]");
        // Too narrow for 6 digits: every digit rather than an empty or widened window.
        assert_eq!(inward(1.0000001, 1.0000002), "[1.0000001, 1.0000002]");
        assert_eq!(inward_list(&[[0.0, 24.50546264648437], [70.26599121093751, 150.0]]), "[0, 24.5], [70.3, 150]");
    }

    #[test]
    fn huge_and_tiny_magnitudes() {
        assert_eq!(value(1.5e300), "1.5e300");
        assert_eq!(value(f64::MAX), "1.798e308");
        assert_eq!(value(-2.5e-300), "-2.5e-300");
        assert_eq!(value(5e-324), "4.941e-324");
        assert_eq!(value(123456.0), "123500");
        assert_eq!(value(1234567.0), "1.235e6");
        assert_eq!(value(12345.6), "12350");
        assert_eq!(outward(-f64::MAX, f64::MAX), "[-1.798e308, 1.798e308]");
        assert_eq!(outward(1e-310, 3e-310), "[1e-310, 3e-310]");
        assert_eq!(outward(0.0, 1e300), "[0, 1e300]");
    }

    #[test]
    fn infinities_and_nan() {
        assert_eq!(value(f64::INFINITY), "inf");
        assert_eq!(value(f64::NEG_INFINITY), "-inf");
        assert_eq!(value(f64::NAN), "NaN");
        assert_eq!(outward(f64::NEG_INFINITY, 2.34567), "[-inf, 2.346]");
        assert_eq!(outward(-2.34567, f64::INFINITY), "[-2.346, inf]");
        assert_eq!(outward(f64::NEG_INFINITY, f64::INFINITY), "[-inf, inf]");
        assert_eq!(inward(0.5, f64::INFINITY), "[0.5, inf]");
    }
}
