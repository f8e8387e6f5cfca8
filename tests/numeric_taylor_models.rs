//! Taylor models: at random points of the domain, the exact value of the modelled
//! function (astro-float, 320 bits, from the exact preimage point) lies in the model's
//! enclosure at that point; remainders shrink at the expected order.

#[path = "numeric_common/mod.rs"]
mod common;

use astro_float::BigFloat;
use common::{P, RM, big, consts, contains_big};
use hnnc::numeric::{Interval, TaylorModel, Univariate};
use proptest::prelude::*;

/// Exact `x_i = mid_i + rad_i z_i` of the models built by `from_box`.
fn preimage(tms: &[TaylorModel], z: &[f64]) -> Vec<BigFloat> {
    tms.iter()
        .enumerate()
        .map(|(i, tm)| {
            let p = tm.poly();
            let mid = p.constant();
            let mut e = vec![0u32; tms.len()];
            e[i] = 1;
            let rad = p.coefficient(&e);
            big(mid).add(&big(rad).mul_full_prec(&big(z[i])), P, RM)
        })
        .collect()
}

fn apply_big(f: Univariate, x: &BigFloat) -> BigFloat {
    let mut cc = consts();
    let one = big(1.0);
    match f {
        Univariate::Exp => x.exp(P, RM, &mut cc),
        Univariate::Sin => x.sin(P, RM, &mut cc),
        Univariate::Cos => x.cos(P, RM, &mut cc),
        Univariate::Tanh => x.tanh(P, RM, &mut cc),
        Univariate::Sigmoid => one.div(&one.add(&x.neg().exp(P, RM, &mut cc), P, RM), P, RM),
        Univariate::Sqrt => x.sqrt(P, RM),
        Univariate::Recip => one.div(x, P, RM),
    }
}

fn boxes(n: usize) -> impl Strategy<Value = Vec<Interval>> {
    prop::collection::vec((-2.0..2.0f64, 0.0..0.6f64), n)
        .prop_map(|v| v.into_iter().map(|(c, r)| Interval::new(c - r, c + r).unwrap()).collect())
}

fn unit_point(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(prop_oneof![Just(-1.0), Just(1.0), -1.0..=1.0f64], n)
}

const FUNCS: [Univariate; 7] = [
    Univariate::Exp,
    Univariate::Sin,
    Univariate::Cos,
    Univariate::Tanh,
    Univariate::Sigmoid,
    Univariate::Sqrt,
    Univariate::Recip,
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn arithmetic_encloses(b in boxes(3), z in unit_point(3), order in 1u32..7, c in -3.0..3.0f64) {
        let x = TaylorModel::from_box(&b, order).unwrap();
        let xe = preimage(&x, &z);
        // f = x0 * x1 - x2^3 * c + x0 + (x1 * x2) * x0
        let f = x[0].mul(&x[1]).unwrap()
            .sub(&x[2].powi_nonneg(3).unwrap().mul_scalar(c)).unwrap()
            .add(&x[0]).unwrap()
            .add(&x[1].mul(&x[2]).unwrap().mul(&x[0]).unwrap()).unwrap();
        let fe = xe[0].mul_full_prec(&xe[1])
            .sub(&xe[2].powi(3, P, RM).mul_full_prec(&big(c)), P, RM)
            .add(&xe[0], P, RM)
            .add(&xe[1].mul_full_prec(&xe[2]).mul_full_prec(&xe[0]), P, RM);
        prop_assert!(contains_big(f.eval_point(&z), &fe), "{} at {:?}", f.eval_point(&z), z);
        prop_assert!(contains_big(f.bound(), &fe));
        prop_assert!(contains_big(f.bound_split(3), &fe));
        let g = f.add_interval(Interval::new(-0.5, 0.25).unwrap()).mul_interval(Interval::new(1.0, 2.0).unwrap());
        prop_assert!(contains_big(g.eval_point(&z), &fe.mul_full_prec(&big(1.5)).add(&big(-0.1), P, RM)));
    }

    #[test]
    fn composition_encloses(b in boxes(2), z in unit_point(2), order in 1u32..8, k in 0usize..7) {
        let f = FUNCS[k];
        let x = TaylorModel::from_box(&b, order).unwrap();
        let xe = preimage(&x, &z);
        // argument g = x0 + 0.5 x0 x1 in [-6, 6] (+ 8 for sqrt / recip to stay in the domain)
        let shift = if matches!(f, Univariate::Sqrt | Univariate::Recip) { 8.0 } else { 0.0 };
        let g = x[0].add(&x[0].mul(&x[1]).unwrap().mul_scalar(0.5)).unwrap().add_interval(Interval::point(shift));
        let ge = xe[0].add(&xe[0].mul_full_prec(&xe[1]).mul_full_prec(&big(0.5)), P, RM).add(&big(shift), P, RM);
        let fg = g.compose(f).unwrap();
        let exact = apply_big(f, &ge);
        prop_assert!(contains_big(fg.eval_point(&z), &exact), "{f:?}: {} at {:?}", fg.eval_point(&z), z);
        prop_assert!(contains_big(fg.bound(), &exact));
    }

    #[test]
    fn integration_encloses(b in boxes(2), z in unit_point(2), order in 2u32..8) {
        // F(z0, z1) = int_{-1}^{z0} sin(x0(s)) x1 ds = x1 (cos(x0(-1)) - cos(x0(z0))) / rad0
        let x = TaylorModel::from_box(&b, order).unwrap();
        let rad0 = x[0].poly().coefficient(&[1, 0]);
        prop_assume!(rad0 > 1e-3);
        let f = x[0].compose(Univariate::Sin).unwrap().mul(&x[1]).unwrap();
        let fi = f.integrate(0).unwrap();
        let mut cc = consts();
        let xe = preimage(&x, &z);
        let xm1 = preimage(&x, &[-1.0, z[1]]);
        let exact = xm1[0].cos(P, RM, &mut cc).sub(&xe[0].cos(P, RM, &mut cc), P, RM).mul_full_prec(&xe[1]).div(&big(rad0), P, RM);
        prop_assert!(contains_big(fi.eval_point(&z), &exact), "{} vs exact", fi.eval_point(&z));
    }

    #[test]
    fn substitution_encloses(b in boxes(2), z in unit_point(2), order in 1u32..7, v in -1.0..=1.0f64, w in 0.0..0.5f64) {
        let x = TaylorModel::from_box(&b, order).unwrap();
        let f = x[0].compose(Univariate::Exp).unwrap().mul(&x[1]).unwrap();
        // point substitution z1 = v equals evaluation there
        let fs = f.substitute(1, Interval::point(v)).unwrap();
        let exact_at = |zz: &[f64]| { let mut cc = consts(); let xe = preimage(&x, zz); xe[0].exp(P, RM, &mut cc).mul_full_prec(&xe[1]) };
        prop_assert!(contains_big(fs.eval_point(&[z[0], 0.3]), &exact_at(&[z[0], v])));
        // interval substitution covers every point of the interval
        let lo = (v - w).max(-1.0);
        let hi = (v + w).min(1.0);
        let fi = f.substitute(1, Interval::new(lo, hi).unwrap()).unwrap();
        prop_assert!(contains_big(fi.eval_point(&[z[0], z[1]]), &exact_at(&[z[0], lo])));
        prop_assert!(contains_big(fi.eval_point(&[z[0], -z[1]]), &exact_at(&[z[0], hi])));
        prop_assert!(f.substitute(1, Interval::new(0.0, 1.5).unwrap()).is_err());
    }

    #[test]
    fn halving_encloses(b in boxes(2), k in prop::collection::vec(-(1i64 << 20)..=(1i64 << 20), 2), order in 1u32..9, var in 0usize..2, upper: bool) {
        // f = exp(x0) x1 on the half z_var in [0, 1] (upper) or [-1, 0], re-parametrised
        // by z_var = (z' +- 1) / 2: the halved model at z' encloses f at the point it
        // stands for (z' on a dyadic grid, so that point is exact in f64)
        let z: Vec<f64> = k.iter().map(|k| *k as f64 / f64::from(1u32 << 20)).collect();
        let x = TaylorModel::from_box(&b, order).unwrap();
        let f = x[0].compose(Univariate::Exp).unwrap().mul(&x[1]).unwrap();
        let h = f.halve(var, upper).unwrap();
        let mut at = z.clone();
        at[var] = if upper { (z[var] + 1.0) / 2.0 } else { (z[var] - 1.0) / 2.0 };
        let mut cc = consts();
        let xe = preimage(&x, &at);
        let exact = xe[0].exp(P, RM, &mut cc).mul_full_prec(&xe[1]);
        prop_assert!(contains_big(h.eval_point(&z), &exact), "{} at {:?} (half of {:?})", h.eval_point(&z), z, at);
        prop_assert!(h.remainder().encloses(f.remainder()));
        prop_assert!(f.halve(2, upper).is_err());
    }
}

/// Remainder width of `sin` composed with the box model over `[c - r, c + r]`.
fn sin_remainder(c: f64, r: f64, order: u32) -> f64 {
    let x = TaylorModel::from_box(&[Interval::new(c - r, c + r).unwrap()], order).unwrap();
    x[0].compose(Univariate::Sin).unwrap().remainder().width_up()
}

#[test]
fn remainder_shrinks_at_order_k_plus_one() {
    for order in [2u32, 3, 4, 5] {
        let w1 = sin_remainder(0.7, 0.4, order);
        let w2 = sin_remainder(0.7, 0.2, order);
        let w3 = sin_remainder(0.7, 0.1, order);
        // exact scaling would be 2^(order+1); require at least 2^order
        let need = f64::from(1u32 << order);
        assert!(w1 / w2 >= need && w2 / w3 >= need, "order {order}: {w1:e} {w2:e} {w3:e}");
    }
}

#[test]
fn remainder_shrinks_with_order() {
    let w: Vec<f64> = (1..=8).map(|k| sin_remainder(0.3, 0.5, k)).collect();
    for pair in w.windows(2) {
        assert!(pair[1] < pair[0], "{w:?}");
    }
    assert!(w[7] < 1e-7, "{w:?}");
}

#[test]
fn quadratic_bound_is_exact() {
    // z^2 - z over [-1, 1] has range [-1/4, 2]
    let t = TaylorModel::from_terms(1, 4, &[(vec![2], 1.0), (vec![1], -1.0)]).unwrap();
    let b = t.bound();
    assert_eq!((b.lo(), b.hi()), (-0.25, 2.0));
    let naive = t.poly().bound_naive();
    assert_eq!((naive.lo(), naive.hi()), (-1.0, 2.0));
}

#[test]
fn linear_models_are_exact() {
    // affine arithmetic on box models introduces no remainder when exact in f64
    let x = TaylorModel::from_box(&[Interval::new(1.0, 3.0).unwrap(), Interval::new(-1.0, 0.0).unwrap()], 4).unwrap();
    let f = x[0].mul_scalar(2.0).add(&x[1].mul_scalar(-0.5)).unwrap();
    assert_eq!(f.remainder(), Interval::ZERO);
    let b = f.bound();
    assert_eq!((b.lo(), b.hi()), (2.0, 6.5));
}

#[test]
fn domain_errors_are_values() {
    let x = TaylorModel::from_box(&[Interval::new(-1.0, 1.0).unwrap()], 4).unwrap();
    assert!(x[0].compose(Univariate::Sqrt).is_err());
    assert!(x[0].recip().is_err());
    let y = TaylorModel::from_box(&[Interval::new(-1.0, 1.0).unwrap(), Interval::ONE], 4).unwrap();
    assert!(x[0].add(&y[0]).is_err());
}

#[test]
fn construction_rejects_or_absorbs_out_of_range_terms() {
    // terms above the order go to the remainder, never overflow the packed exponents
    let t = TaylorModel::from_terms(3, 4, &[(vec![100, 100, 100], 0.5), (vec![1, 0, 0], 2.0)]).unwrap();
    assert_eq!(t.poly().len(), 1);
    assert!(t.remainder().contains(0.5) && t.remainder().contains(-0.5));
    assert!(TaylorModel::from_terms(2, 4, &[(vec![1, 0, 0], 1.0)]).is_err());
    assert!(TaylorModel::from_terms(2, 4, &[(vec![101, 0], 1.0)]).is_err());
    assert!(TaylorModel::from_box(&[Interval::ONE; 16], 2).is_err());
    assert_eq!(t.poly().coefficient(&[1, 0, 0, 0, 0]), 0.0);
    assert_eq!(t.poly().coefficient(&[1]), 2.0);
}

#[test]
fn unbounded_inputs_give_unbounded_not_wrong_models() {
    let x = TaylorModel::from_box(&[Interval::new(0.0, f64::INFINITY).unwrap()], 3).unwrap();
    let b = x[0].mul(&x[0]).unwrap().bound();
    assert!(b.hi() == f64::INFINITY && b.lo() <= 0.0);
}

#[test]
fn linear_dominated_bounder_is_tighter() {
    // p = z0 + z1 + 0.5 z0 z1 has range [-1.5, 2.5]; term-wise bounds give [-2.5, 2.5]
    let t = TaylorModel::from_terms(2, 4, &[(vec![1, 0], 1.0), (vec![0, 1], 1.0), (vec![1, 1], 0.5)]).unwrap();
    let b = t.bound();
    let l = t.bound_ldb(8);
    assert_eq!(b.lo(), -2.5);
    assert!(l.lo() > -1.6 && l.lo() <= -1.5, "{l}");
    assert!(l.hi() >= 2.5 && l.hi() <= b.hi());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn linear_dominated_bounder_encloses(b in boxes(3), z in unit_point(3), order in 1u32..5, c in -3.0..3.0f64) {
        let x = TaylorModel::from_box(&b, order).unwrap();
        let f = x[0].mul(&x[1]).unwrap().sub(&x[2].compose(Univariate::Sin).unwrap().mul_scalar(c)).unwrap().add(&x[0]).unwrap();
        let mut cc = consts();
        let xe = preimage(&x, &z);
        let fe = xe[0].mul_full_prec(&xe[1]).sub(&xe[2].sin(P, RM, &mut cc).mul_full_prec(&big(c)), P, RM).add(&xe[0], P, RM);
        let l = f.bound_ldb(6);
        prop_assert!(contains_big(l, &fe), "{l} at {z:?}");
        prop_assert!(f.bound().encloses(l));
        // each end computed alone is the same number
        prop_assert_eq!(f.bound_ldb_end(6, false), l.lo());
        prop_assert_eq!(f.bound_ldb_end(6, true), l.hi());
        // the polynomial's bound must contain its values on a grid (incl. all corners)
        let pl = f.poly().bound_ldb(6);
        let g = |i: i32| -1.0 + 0.2 * f64::from(i);
        for (i, j, k) in (0..=10).flat_map(|i| (0..=10).flat_map(move |j| (0..=10).map(move |k| (i, j, k)))) {
            let v = f.poly().eval_approx(&[g(i), g(j), g(k)]);
            prop_assert!(pl.lo() <= v + 1e-12 && v - 1e-12 <= pl.hi(), "{pl} vs {v}");
        }
    }
}

/// The coefficient rounding of products (bounded a priori, `Accumulated`) and of scalar
/// multiples (exactly) is in the remainder: the exact products of `0.1 + 0.3 z` and
/// `0.7 - 0.9 z` (and of their square by 1/3) are not doubles, and without the remainder
/// the model misses them at `z = +-1`.
#[test]
fn products_carry_their_coefficient_rounding() {
    let a = TaylorModel::constant(1, 4, Interval::point(0.1))
        .unwrap()
        .add(&TaylorModel::variable(1, 4, 0).unwrap().mul_scalar(0.3))
        .unwrap();
    let b = TaylorModel::constant(1, 4, Interval::point(0.7))
        .unwrap()
        .sub(&TaylorModel::variable(1, 4, 0).unwrap().mul_scalar(0.9))
        .unwrap();
    let third = 1.0 / 3.0;
    let prod = a.mul(&b).unwrap();
    let scaled = prod.mul(&prod).unwrap().mul_scalar(third);
    let mut missed = 0;
    for z in [-1.0, 1.0] {
        let ae = big(0.1).add(&big(0.3).mul_full_prec(&big(z)), P, RM);
        let be = big(0.7).sub(&big(0.9).mul_full_prec(&big(z)), P, RM);
        let pe = ae.mul_full_prec(&be);
        let se = pe.mul_full_prec(&pe).mul_full_prec(&big(third));
        assert!(contains_big(prod.eval_point(&[z]), &pe), "a b at z = {z}");
        assert!(contains_big(scaled.eval_point(&[z]), &se), "(a b)^2 / 3 at z = {z}");
        missed += usize::from(!contains_big(prod.with_remainder(Interval::ZERO).eval_point(&[z]), &pe));
        missed += usize::from(!contains_big(scaled.with_remainder(Interval::ZERO).eval_point(&[z]), &se));
    }
    assert!(missed > 0, "the exact values are doubles: the test cannot fail");
}

/// The division of integration is rounded and the rounding is in the remainder:
/// `integral_{-1}^{z} c s^e ds = c (z^(e+1) + 1) / (e+1)` for `1 s^2` and `0.1 s^4` has the
/// coefficients 1/3 and 0.1/5, which are not doubles; at `z = 0` and `z = 1` the
/// polynomial's evaluation is exact, so without the remainder the model misses the value.
#[test]
fn integration_carries_its_division_rounding() {
    let mut missed = 0;
    for (c, e) in [(1.0, 2usize), (0.1, 4)] {
        let f = TaylorModel::from_terms(1, 8, &[(vec![e as u32], c)]).unwrap();
        assert_eq!(f.remainder(), Interval::ZERO, "the integrand is exact");
        let fi = f.integrate(0).unwrap();
        for z in [-0.5, 0.0, 0.25, 1.0] {
            let zb = big(z);
            let power = (0..e).fold(zb.clone(), |a, _| a.mul_full_prec(&zb)); // z^(e+1)
            let exact = big(c).mul_full_prec(&power.add(&big(1.0), P, RM)).div(&big((e + 1) as f64), P, RM);
            assert!(contains_big(fi.eval_point(&[z]), &exact), "{c} s^{e}: {} at z = {z}", fi.eval_point(&[z]));
            missed += usize::from(!contains_big(fi.with_remainder(Interval::ZERO).eval_point(&[z]), &exact));
        }
    }
    assert!(missed > 0, "the exact values are doubles: the test cannot fail");
}
