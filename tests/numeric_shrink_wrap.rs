//! Shrink wrapping (`numeric::taylor::shrink_wrap`): every point `p(z) + j` of the original
//! models (`z` in the domain, `j` in the remainders) is a value of the wrapped models at
//! some `w` in the domain. The test finds `w` by Newton's method in `f64` and checks that it
//! lies in `[-1, 1]^d` (up to the solver's tolerance), for random models with a dominant
//! linear part.

#![allow(clippy::needless_range_loop)] // small dense matrices indexed by row and column

mod numeric_common;

use hnnc::numeric::taylor::shrink_wrap;
use hnnc::numeric::{Interval, TaylorModel};
use proptest::prelude::*;

fn eval(models: &[TaylorModel], z: &[f64]) -> Vec<f64> {
    models.iter().map(|m| m.poly().eval_approx(z)).collect()
}

/// Solves `models(w) = target` from `w = start`; `None` when it does not converge.
fn newton(models: &[TaylorModel], target: &[f64], start: &[f64]) -> Option<Vec<f64>> {
    let d = target.len();
    let mut w = start.to_vec();
    for _ in 0..60 {
        let f: Vec<f64> = eval(models, &w).iter().zip(target).map(|(a, b)| a - b).collect();
        if f.iter().all(|v| v.abs() < 1e-13) {
            return Some(w);
        }
        let mut jac = vec![vec![0.0; d + 1]; d];
        for k in 0..d {
            let mut wp = w.clone();
            let h = 1e-7;
            wp[k] += h;
            let fp = eval(models, &wp);
            for i in 0..d {
                jac[i][k] = (fp[i] - target[i] - f[i]) / h;
            }
        }
        for i in 0..d {
            jac[i][d] = f[i];
        }
        let step = numeric_common::solve_augmented(jac)?;
        for k in 0..d {
            w[k] -= step[k];
        }
    }
    None
}

fn model_strategy() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>, Vec<f64>, u64)> {
    (2usize..=3).prop_flat_map(|d| {
        (
            Just(d),
            proptest::collection::vec(-0.3f64..0.3, d * d), // perturbation of the linear part
            proptest::collection::vec(-0.05f64..0.05, d * 3), // quadratic coefficients
            proptest::collection::vec(1e-6f64..2e-2, d),    // remainder radii
            any::<u64>(),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn wrapped_models_hold_every_point((d, lin, quad, rad, seed) in model_strategy()) {
        let order = 3;
        let mut models = Vec::new();
        for i in 0..d {
            let mut terms: Vec<(Vec<u32>, f64)> = vec![(vec![0; d], 0.1 * i as f64)];
            for k in 0..d {
                let mut e = vec![0; d];
                e[k] = 1;
                let diag = if i == k { 1.0 } else { 0.0 };
                terms.push((e, diag + lin[i * d + k]));
            }
            // z_i^2, z_0 z_1 and z_(d-1)^2 terms
            let mut e = vec![0; d];
            e[i] = 2;
            terms.push((e, quad[i * 3]));
            let mut e = vec![0; d];
            e[0] += 1;
            e[1] += 1;
            terms.push((e, quad[i * 3 + 1]));
            let mut e = vec![0; d];
            e[d - 1] += 2;
            terms.push((e, quad[i * 3 + 2]));
            let m = TaylorModel::from_terms(d, order, &terms).unwrap();
            models.push(m.with_remainder(Interval::new(-rad[i], rad[i]).unwrap()));
        }
        // A dominant linear part and small remainders: the wrap must succeed.
        let wrapped = shrink_wrap(&models);
        prop_assert!(wrapped.is_some(), "not wrapped: {models:?}");
        let wrapped = wrapped.unwrap();
        for w in &wrapped {
            prop_assert!(w.remainder().mag() < 1e-12, "a remainder was left: {:?}", w.remainder());
        }
        let mut state = seed | 1;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for sample in 0..64 {
            // corners of the domain and of the remainders first, then random points
            let z: Vec<f64> = (0..d).map(|k| if sample < 8 { if (sample >> k) & 1 == 1 { 1.0 } else { -1.0 } } else { next() }).collect();
            let j: Vec<f64> = (0..d).map(|k| if sample < 8 { if (sample >> (k + 1)) & 1 == 1 { rad[k] } else { -rad[k] } } else { next() * rad[k] }).collect();
            let target: Vec<f64> = eval(&models, &z).iter().zip(&j).map(|(a, b)| a + b).collect();
            let w = newton(&wrapped, &target, &z);
            prop_assert!(w.is_some(), "Newton did not converge for z = {z:?}, j = {j:?}");
            let w = w.unwrap();
            prop_assert!(w.iter().all(|v| v.abs() <= 1.0 + 1e-9), "preimage {w:?} outside the domain (z = {z:?}, j = {j:?})");
        }
    }
}

/// A point state leaves a variable unused: the rows that depend on the others take their
/// remainders into it, and every point is still a value of the wrapped models.
#[test]
fn unused_variables_take_remainders() {
    let d = 3;
    // x0 = z0 + 0.1 z1, x1 = 0.5 z0 - z1 + 0.02 z0^2, x2 = 2 x0 (no own variable; z2 unused)
    let rows: Vec<Vec<(Vec<u32>, f64)>> = vec![
        vec![(vec![1, 0, 0], 1.0), (vec![0, 1, 0], 0.1)],
        vec![(vec![1, 0, 0], 0.5), (vec![0, 1, 0], -1.0), (vec![2, 0, 0], 0.02)],
        vec![(vec![0, 0, 0], 3.0), (vec![1, 0, 0], 2.0), (vec![0, 1, 0], 0.2)],
    ];
    let rad = [1e-3, 2e-3, 5e-3];
    let models: Vec<TaylorModel> = rows
        .iter()
        .zip(rad)
        .map(|(t, r)| TaylorModel::from_terms(d, 3, t).unwrap().with_remainder(Interval::new(-r, r).unwrap()))
        .collect();
    let wrapped = shrink_wrap(&models).expect("wrapped");
    for w in &wrapped {
        assert!(w.remainder().mag() < 1e-12, "a remainder was left: {:?}", w.remainder());
    }
    for corner in 0..64 {
        let z: Vec<f64> = (0..2).map(|k| if (corner >> k) & 1 == 1 { 1.0 } else { -1.0 }).chain([0.0]).collect();
        let j: Vec<f64> = (0..3).map(|k| if (corner >> (k + 2)) & 1 == 1 { rad[k] } else { -rad[k] }).collect();
        let target: Vec<f64> = eval(&models, &z).iter().zip(&j).map(|(a, b)| a + b).collect();
        let w = newton(&wrapped, &target, &z).expect("Newton converges");
        assert!(w.iter().all(|v| v.abs() <= 1.0 + 1e-9), "preimage {w:?} outside the domain (z = {z:?}, j = {j:?})");
    }
}

#[test]
fn zero_remainders_and_singular_parts_are_left_alone() {
    let exact =
        TaylorModel::from_box(&[Interval::new(0.0, 1.0).unwrap(), Interval::new(2.0, 3.0).unwrap()], 3).unwrap();
    assert!(shrink_wrap(&exact).is_none());
    let dependent: Vec<TaylorModel> = (0..3)
        .map(|_| {
            TaylorModel::from_terms(3, 3, &[(vec![1, 1, 0], 1.0)])
                .unwrap()
                .with_remainder(Interval::new(-1e-3, 1e-3).unwrap())
        })
        .collect();
    // No linear part at all and only one free variable for three rows: declined.
    assert!(shrink_wrap(&dependent).is_none());
}
