//! `sin` and `cos` over intervals: endpoint enclosures plus the periodic extrema inside.

use super::Interval;
use super::elementary::{TRIG_MAX_ARG, cos_point, sin_point};
use crate::numeric::rounding::{add_down, mul_down, mul_up};

/// `f64` below and above pi: `PI_LO < pi < pi_hi()` (`consts::PI` is the nearest double,
/// which lies below pi).
const PI_LO: f64 = std::f64::consts::PI;
fn pi_hi() -> f64 {
    PI_LO.next_up()
}

/// `true` if some point `offset_k = (phase + 2k) * pi` (phase in half-turns) may lie in
/// `x`. Overlapping enclosures count as a hit, which is the sound direction.
fn may_contain_critical(x: Interval, phase: f64) -> bool {
    // approximate k range, then test a few candidates rigorously
    let k_lo = ((x.lo / PI_LO - phase) / 2.0).floor() - 1.0;
    let k_hi = ((x.hi / PI_LO - phase) / 2.0).ceil() + 1.0;
    let mut k = k_lo;
    while k <= k_hi {
        let m = phase + 2.0 * k; // exact: small integers and halves
        let (a, b) =
            if m >= 0.0 { (mul_down(m, PI_LO), mul_up(m, pi_hi())) } else { (mul_down(m, pi_hi()), mul_up(m, PI_LO)) };
        if b >= x.lo && a <= x.hi {
            return true;
        }
        k += 1.0;
    }
    false
}

fn periodic(x: Interval, at: fn(f64) -> Interval, max_phase: f64, min_phase: f64) -> Interval {
    if !x.is_bounded() || x.mag() > TRIG_MAX_ARG || x.width_up() >= add_down(PI_LO, PI_LO) {
        return Interval::UNIT;
    }
    let a = at(x.lo);
    let b = at(x.hi);
    let mut r = a.hull(b);
    if may_contain_critical(x, max_phase) {
        r = Interval::from_bounds(r.lo, 1.0);
    }
    if may_contain_critical(x, min_phase) {
        r = Interval::from_bounds(-1.0, r.hi);
    }
    r.intersect(Interval::UNIT).unwrap_or(Interval::UNIT)
}

impl Interval {
    /// Encloses `sin(x)` for every `x in self`; `[-1, 1]` for wide or huge arguments.
    /// Sound under rounding.
    pub fn sin(self) -> Interval {
        periodic(self, sin_point, 0.5, -0.5)
    }

    /// Encloses `cos(x)` for every `x in self`; `[-1, 1]` for wide or huge arguments.
    /// Sound under rounding.
    pub fn cos(self) -> Interval {
        periodic(self, cos_point, 0.0, 1.0)
    }
}
