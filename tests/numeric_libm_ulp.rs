//! The documented libm error bound: for each function, the exact value (astro-float,
//! 320 bits) lies within `LIBM_CLAIMED_ULPS` representable steps of the libm result,
//! on many random points and on hard cases (near extrema and zeros, tiny and huge
//! arguments, subnormals).

#![allow(clippy::disallowed_methods)] // the tests compare libm itself against the reference

#[path = "numeric_common/mod.rs"]
mod common;

use common::{P, RM, big, consts, ulps_from};
use hnnc::numeric::interval::elementary::{LIBM_CLAIMED_ULPS, LIBM_WIDEN_ULPS, TRIG_MAX_ARG};
use proptest::prelude::*;

fn hard_points() -> Vec<f64> {
    let mut v = vec![0.0, -0.0, 1e-300, -1e-300, f64::from_bits(1), f64::MIN_POSITIVE, 1e-8, 0.5, 1.0, 2.0, 10.0];
    for k in -40i32..=40 {
        let h = f64::from(k) * std::f64::consts::FRAC_PI_2;
        v.extend([h, h.next_up(), h.next_down(), h + 1e-9, h - 1e-9]);
    }
    for e in [1e3, 1e4, 1e5, 9.9e5, 355.0, 710.0, 22.0, 103_993.0] {
        v.extend([e, -e]);
    }
    v
}

fn check(x: f64) -> u32 {
    let mut cc = consts();
    let bx = big(x);
    let mut worst = 0;
    if x.abs() <= TRIG_MAX_ARG {
        worst = worst.max(ulps_from(libm::sin(x), &bx.sin(P, RM, &mut cc)));
        worst = worst.max(ulps_from(libm::cos(x), &bx.cos(P, RM, &mut cc)));
    }
    if (-745.0..709.0).contains(&x) && libm::exp(x) > 0.0 && libm::exp(x) >= f64::MIN_POSITIVE {
        worst = worst.max(ulps_from(libm::exp(x), &bx.exp(P, RM, &mut cc)));
    }
    worst = worst.max(ulps_from(libm::tanh(x), &bx.tanh(P, RM, &mut cc)));
    if x > 0.0 {
        worst = worst.max(ulps_from(libm::log(x), &bx.ln(P, RM, &mut cc)));
    }
    worst
}

#[test]
fn claimed_bound_has_margin() {
    const { assert!(LIBM_CLAIMED_ULPS < LIBM_WIDEN_ULPS) };
}

#[test]
fn hard_points_within_claimed_ulps() {
    for x in hard_points() {
        let u = check(x);
        assert!(u <= LIBM_CLAIMED_ULPS, "x = {x:e}: {u} ulps");
    }
}

#[test]
fn exp_subnormal_results_within_claimed_ulps() {
    // results in the subnormal range: error measured in representable steps
    let mut cc = consts();
    for i in 0..200 {
        let x = -708.5 - f64::from(i) * 0.15;
        let u = ulps_from(libm::exp(x), &big(x).exp(P, RM, &mut cc));
        assert!(u <= LIBM_CLAIMED_ULPS, "exp({x}) {u} ulps");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn random_points_within_claimed_ulps(x in prop_oneof![-10.0..10.0f64, -700.0..700.0f64, -1e6..1e6f64, 1e-12..1e-4f64, prop::num::f64::POSITIVE]) {
        let u = check(x);
        prop_assert!(u <= LIBM_CLAIMED_ULPS, "x = {x:e}: {u} ulps");
    }
}
