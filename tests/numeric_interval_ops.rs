//! Interval arithmetic: for random intervals and random points inside them, both the
//! f64 result and the exact result (astro-float, 320 bits) of every operation on the
//! points lie inside the interval result; plus hard cases.

#![allow(clippy::disallowed_methods)] // the tests compare libm itself against the reference

#[path = "numeric_common/mod.rs"]
mod common;

use common::{P, RM, big, consts, contains_big, point_in};
use hnnc::numeric::Interval;
use proptest::prelude::*;

fn any_mag() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        -10.0..10.0f64,
        -1e-3..1e-3f64,
        -1e300..1e300f64,
        prop::num::f64::NORMAL,
        prop::num::f64::SUBNORMAL,
        Just(0.0),
        Just(0.1),
        Just(0.2),
        Just(1.0),
    ]
}

fn interval(s: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = Interval> {
    (s.clone(), s).prop_map(|(a, b)| Interval::new(a.min(b), a.max(b)).unwrap())
}

fn iv_and_point(s: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = (Interval, f64)> {
    (interval(s), prop_oneof![Just(0.0), Just(1.0), 0.0..=1.0f64]).prop_map(|(iv, t)| (iv, point_in(iv, t)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn add_sub_mul_div_enclose((a, x) in iv_and_point(any_mag()), (b, y) in iv_and_point(any_mag())) {
        let (bx, by) = (big(x), big(y));
        let s = a + b;
        prop_assert!(s.contains(x + y) || !(x + y).is_finite());
        prop_assert!(contains_big(s, &bx.add(&by, P, RM)));
        let d = a - b;
        prop_assert!(d.contains(x - y) || !(x - y).is_finite());
        prop_assert!(contains_big(d, &bx.sub(&by, P, RM)));
        let m = a * b;
        prop_assert!(m.contains(x * y) || !(x * y).is_finite());
        prop_assert!(contains_big(m, &bx.mul_full_prec(&by)));
        match a.checked_div(b) {
            Ok(q) => {
                prop_assert!(q.contains(x / y) || !(x / y).is_finite());
                prop_assert!(contains_big(q, &bx.div(&by, P, RM)));
            }
            Err(_) => prop_assert!(b.contains_zero()),
        }
    }

    #[test]
    fn sqrt_powi_abs_min_max_enclose((a, x) in iv_and_point(any_mag()), (b, y) in iv_and_point(any_mag()), n in 0u32..9) {
        let bx = big(x);
        if let Ok(r) = a.sqrt() {
            prop_assert!(r.contains(libm::sqrt(x)));
            prop_assert!(contains_big(r, &bx.sqrt(P, RM)));
        } else {
            prop_assert!(a.lo() < 0.0);
        }
        let p = a.powi_nonneg(n);
        prop_assert!(contains_big(p, &bx.powi(n as usize, P, RM)));
        prop_assert!(a.sqr().contains(x * x) || !(x * x).is_finite());
        prop_assert!(a.abs().contains(x.abs()));
        prop_assert!(a.min(b).contains(x.min(y)));
        prop_assert!(a.max(b).contains(x.max(y)));
        prop_assert!((-a).contains(-x));
    }

    #[test]
    fn exp_ln_tanh_sigmoid_enclose((a, x) in iv_and_point(-745.0..709.0f64), (b, y) in iv_and_point(prop_oneof![1e-300..1e300f64, 0.5..2.0f64, prop::num::f64::POSITIVE])) {
        let mut cc = consts();
        let bx = big(x);
        prop_assert!(contains_big(a.exp(), &bx.exp(P, RM, &mut cc)));
        prop_assert!(contains_big(a.tanh(), &bx.tanh(P, RM, &mut cc)));
        let sig = big(1.0).div(&big(1.0).add(&bx.neg().exp(P, RM, &mut cc), P, RM), P, RM);
        prop_assert!(contains_big(a.sigmoid(), &sig));
        if b.lo() > 0.0 {
            let l = b.ln().unwrap();
            prop_assert!(contains_big(l, &big(y).ln(P, RM, &mut cc)));
        } else {
            prop_assert!(b.ln().is_err());
        }
    }

    #[test]
    fn sin_cos_enclose((a, x) in iv_and_point(prop_oneof![-8.0..8.0f64, -1e5..1e5f64, -1e-8..1e-8f64])) {
        let mut cc = consts();
        let bx = big(x);
        let s = a.sin();
        let c = a.cos();
        prop_assert!(contains_big(s, &bx.sin(P, RM, &mut cc)), "sin {a} at {x}");
        prop_assert!(contains_big(c, &bx.cos(P, RM, &mut cc)), "cos {a} at {x}");
    }

    #[test]
    fn sin_cos_near_extrema(k in -50i32..50, off in -1e-9..1e-9f64, w in 0.0..1e-6f64, t in 0.0..=1.0f64) {
        // intervals around multiples of pi/2, where max/min detection matters
        let mut cc = consts();
        let c = f64::from(k) * std::f64::consts::FRAC_PI_2 + off;
        let a = Interval::new(c - w, c + w).unwrap();
        let x = point_in(a, t);
        let bx = big(x);
        prop_assert!(contains_big(a.sin(), &bx.sin(P, RM, &mut cc)));
        prop_assert!(contains_big(a.cos(), &bx.cos(P, RM, &mut cc)));
    }
}

#[test]
fn point_sum_is_widened_only_when_inexact() {
    let s = Interval::point(0.1) + Interval::point(0.2);
    assert!(s.lo() < s.hi(), "0.1 + 0.2 is inexact, must be widened");
    assert!(contains_big(s, &big(0.1).add(&big(0.2), P, RM)));
    let e = Interval::point(0.5) + Interval::point(0.25);
    assert_eq!((e.lo(), e.hi()), (0.75, 0.75), "exact sums stay points");
    let m = Interval::point(3.0) * Interval::point(7.0);
    assert_eq!((m.lo(), m.hi()), (21.0, 21.0));
    let q = Interval::point(1.0).checked_div(Interval::point(3.0)).unwrap();
    assert!(q.lo() < q.hi() && contains_big(q, &big(1.0).div(&big(3.0), P, RM)));
}

#[test]
fn large_cancellation() {
    let a = Interval::point(1e16) + Interval::point(1.0);
    let d = a - Interval::point(1e16);
    assert!(d.contains(1.0), "{d}");
    let big_small = Interval::point(1.0) + Interval::point(1e-300);
    assert!(big_small.hi() > 1.0 && big_small.lo() == 1.0);
}

#[test]
fn division_by_zero_is_an_error_and_nan_never_escapes() {
    assert!(Interval::ONE.checked_div(Interval::new(-1.0, 1.0).unwrap()).is_err());
    assert!(Interval::ONE.checked_div(Interval::ZERO).is_err());
    assert!(Interval::new(f64::NAN, 1.0).is_err());
    assert!(Interval::new(2.0, 1.0).is_err());
    let inf = Interval::new(1.0, f64::INFINITY).unwrap();
    let r = inf - inf;
    assert!(!r.lo().is_nan() && !r.hi().is_nan());
    let z = Interval::ZERO * Interval::ENTIRE;
    assert_eq!((z.lo(), z.hi()), (0.0, 0.0));
    assert!(Interval::new(-1.0, 4.0).unwrap().sqrt().is_err());
    assert!(Interval::new(0.0, 4.0).unwrap().ln().is_err());
    assert_eq!(Interval::point(f64::NAN), Interval::ENTIRE);
}

#[test]
fn overflow_and_subnormals() {
    let big_iv = Interval::point(1e308) * Interval::point(10.0);
    assert!(big_iv.lo() == f64::MAX && big_iv.hi() == f64::INFINITY);
    let tiny = Interval::point(f64::from_bits(1)) * Interval::point(0.5);
    assert!(tiny.lo() <= 0.0 && tiny.hi() >= f64::from_bits(1) * 0.5);
    let e = Interval::point(1000.0).exp();
    assert!(e.hi() == f64::INFINITY && e.lo() > 1e300);
    let e = Interval::point(-1000.0).exp();
    assert!(e.lo() == 0.0 && e.hi() > 0.0);
}

#[test]
fn trig_wide_or_huge_arguments_fall_back() {
    assert_eq!(Interval::new(0.0, 7.0).unwrap().sin(), Interval::UNIT);
    assert_eq!(Interval::point(1e300).sin(), Interval::UNIT);
    let s = Interval::new(1.0, 2.0).unwrap().sin();
    assert_eq!(s.hi(), 1.0, "contains pi/2");
    assert!(s.lo() > 0.84 && s.lo() < 0.8415);
    let c = Interval::new(-0.1, 0.1).unwrap().cos();
    assert_eq!(c.hi(), 1.0);
    let c = Interval::new(3.0, 3.3).unwrap().cos();
    assert_eq!(c.lo(), -1.0);
    let s = Interval::new(0.1, 0.2).unwrap().sin();
    assert!(s.lo() > 0.0998 && s.hi() < 0.1988);
}
