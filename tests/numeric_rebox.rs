//! Re-boxing (`numeric::taylor::rebox`): every point `p(z) + j` of the original models (`z`
//! in the domain, `j` in the remainders) is a value `c + M y + r` of the re-boxed linear
//! models at some `y` in the domain, `r` in their remainders. The test solves `M y = x - c`
//! in `f64` and checks that `y` lies in `[-1, 1]^d`, up to what the remainders and the
//! solver's rounding allow, for random models: dominant linear parts, nearly parallel
//! columns (where shrink wrapping declines) and rank-deficient ones. It also checks that the
//! box is tight (some sample reaches near its side), so a bound weakened inward fails.

#![allow(clippy::needless_range_loop)] // small dense matrices indexed by row and column

mod numeric_common;

use hnnc::numeric::taylor::{absorb, rebox, rebox_noise};
use hnnc::numeric::{Interval, TaylorModel};
use proptest::prelude::*;

fn linear(models: &[TaylorModel]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let d = models.len();
    let c = models.iter().map(|m| m.poly().constant()).collect();
    let a = models
        .iter()
        .map(|m| {
            (0..d)
                .map(|k| {
                    let mut e = vec![0; d];
                    e[k] = 1;
                    m.poly().coefficient(&e)
                })
                .collect()
        })
        .collect();
    (c, a)
}

/// `y` with `a y = b`; `None` when singular.
fn solve(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    numeric_common::solve_augmented(a.iter().zip(b).map(|(r, v)| r.iter().copied().chain([*v]).collect()).collect())
}

fn models_of(d: usize, a: &[f64], quad: &[f64], rad: &[f64]) -> Vec<TaylorModel> {
    (0..d)
        .map(|i| {
            let mut terms: Vec<(Vec<u32>, f64)> = vec![(vec![0; d], 0.3 * i as f64 - 0.2)];
            for k in 0..d {
                let mut e = vec![0; d];
                e[k] = 1;
                terms.push((e, a[i * d + k]));
            }
            let mut e = vec![0; d];
            e[i] = 2;
            terms.push((e, quad[i * 2]));
            let mut e = vec![0; d];
            e[0] += 1;
            e[d - 1] += 1;
            terms.push((e, quad[i * 2 + 1]));
            let m = TaylorModel::from_terms(d, 3, &terms).unwrap();
            m.with_remainder(Interval::new(-rad[i], rad[i]).unwrap())
        })
        .collect()
}

struct Xorshift(u64);

impl Xorshift {
    /// Uniform in `[-1, 1]`.
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// How far outside `[-1, 1]` a preimage under the re-boxed frame `m` may lie: the f64
/// evaluation and solving, plus the re-boxed remainders in units of the domain (relative
/// to the columns).
fn tolerance(m: &[Vec<f64>], boxed: &[TaylorModel]) -> f64 {
    let d = m.len();
    let slack: f64 = boxed.iter().map(|b| b.remainder().mag()).fold(0.0, f64::max);
    let col_min =
        (0..d).map(|k| (0..d).map(|i| m[i][k].abs()).fold(0.0, f64::max)).fold(f64::INFINITY, f64::min).max(1e-300);
    1e-9 + slack / col_min
}

/// The largest `|y_k|` over samples of `models` (corners first), or an error naming a
/// sample whose preimage lies outside the domain.
fn largest_preimage(models: &[TaylorModel], boxed: &[TaylorModel], rad: &[f64], seed: u64) -> Result<f64, String> {
    let d = models.len();
    let (c, m) = linear(boxed);
    let tol = tolerance(&m, boxed);
    let mut rng = Xorshift(seed | 1);
    let mut largest = 0.0f64;
    for sample in 0..256 {
        let corner = |k: usize| if (sample >> k) & 1 == 1 { 1.0 } else { -1.0 };
        let z: Vec<f64> = (0..d).map(|k| if sample < 64 { corner(k) } else { rng.next() }).collect();
        let j: Vec<f64> =
            (0..d).map(|k| if sample < 64 { corner(k + d) * rad[k] } else { rng.next() * rad[k] }).collect();
        let x: Vec<f64> = models.iter().zip(&j).map(|(p, jk)| p.poly().eval_approx(&z) + jk).collect();
        let rhs: Vec<f64> = x.iter().zip(&c).map(|(a, b)| a - b).collect();
        let Some(y) = solve(&m, &rhs) else { return Err("singular re-boxed frame".into()) };
        if y.iter().any(|v| v.abs() > 1.0 + tol) {
            return Err(format!("preimage {y:?} outside the domain (z = {z:?}, j = {j:?})"));
        }
        largest = largest.max(y.iter().fold(0.0, |a: f64, v| a.max(v.abs())));
    }
    Ok(largest)
}

fn strategy() -> impl Strategy<Value = (usize, u8, Vec<f64>, Vec<f64>, Vec<f64>, u64)> {
    (2usize..=4, 0u8..4).prop_flat_map(|(d, kind)| {
        (
            Just(d),
            Just(kind),
            proptest::collection::vec(-1.0f64..1.0, d * d),
            proptest::collection::vec(-0.05f64..0.05, d * 2),
            proptest::collection::vec(1e-6f64..0.2, d),
            any::<u64>(),
        )
    })
}

/// The linear part of each kind: 0 dominant diagonal, 1 nearly parallel columns (an ACC
/// flowpipe's shape), 2 one column of zeros (a point state), 3 a last row affine in the
/// last variable alone (a parameter carried as a state; the caller gives it no remainder).
fn linear_part(d: usize, kind: u8, r: &[f64]) -> Vec<f64> {
    let mut a = vec![0.0; d * d];
    for i in 0..d {
        for k in 0..d {
            a[i * d + k] = match kind {
                0 => f64::from(i == k) + 0.3 * r[i * d + k],
                1 => 1.0 + 0.5 * r[i] + 1e-4 * r[i * d + k],
                2 if k == d - 1 => 0.0,
                3 if i == d - 1 => 0.2 * f64::from(k == d - 1),
                _ => f64::from(i == k) + 0.3 * r[i * d + k],
            };
        }
    }
    a
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn reboxed_models_hold_every_point((d, kind, r, quad, rad, seed) in strategy()) {
        let mut models = models_of(d, &linear_part(d, kind, &r), &quad, &rad);
        let mut rad = rad;
        if kind == 3 {
            let c = models[d - 1].poly().constant();
            let mut e = vec![0; d];
            e[d - 1] = 1;
            models[d - 1] = TaylorModel::from_terms(d, 3, &[(vec![0; d], c), (e, 0.2)]).unwrap();
            rad[d - 1] = 0.0;
        }
        let boxed = rebox(&models);
        prop_assert!(boxed.is_some(), "not re-boxed: {models:?}");
        let boxed = boxed.unwrap().models;
        if kind == 3 {
            prop_assert_eq!(&boxed[d - 1], &models[d - 1], "the parameter's row was re-boxed");
        }
        for b in &boxed {
            prop_assert!(b.poly().degree() <= 1, "not linear: {b:?}");
            prop_assert!(b.remainder().mag() < 1e-9, "a remainder was left: {:?}", b.remainder());
        }
        let largest = largest_preimage(&models, &boxed, &rad, seed);
        prop_assert!(largest.is_ok(), "{}", largest.unwrap_err());
        // Tight: the samples include the extreme corners of the linear part in the frame's
        // first direction, which reach close to the side of the box.
        prop_assert!(largest.unwrap() > 0.5, "the box is far from the samples");
    }
}

/// A box shrunk by 2 % inward no longer holds every point: the test above can fail.
#[test]
fn a_box_shrunk_inward_is_caught() {
    let d = 3;
    let r: Vec<f64> = (0..d * d).map(|k| ((k * 7 % 5) as f64 - 2.0) / 2.0).collect();
    let rad = [0.05, 0.1, 0.02];
    let models = models_of(d, &linear_part(d, 1, &r), &[0.01, -0.02, 0.03, 0.0, 0.01, 0.02], &rad);
    let boxed = rebox(&models).expect("re-boxed").models;
    assert!(largest_preimage(&models, &boxed, &rad, 7).is_ok());
    let shrunk: Vec<TaylorModel> = boxed
        .iter()
        .map(|b| {
            let c = b.poly().constant();
            let lin = b.add_interval(Interval::point(-c)).mul_scalar(0.98);
            lin.add_interval(Interval::point(c)).with_remainder(Interval::ZERO)
        })
        .collect();
    assert!(largest_preimage(&models, &shrunk, &rad, 7).is_err(), "a shrunk box passed");
}

/// The frame maps the old variables to the new ones: for linear models without
/// remainders, `y = frame z + const` exactly (up to rounding).
#[test]
fn the_frame_is_the_variables_sensitivity() {
    let d = 3;
    let a = [2.0, 0.5, 0.0, 1.0, 1.0, 0.1, 0.0, -0.3, 0.7];
    let models = models_of(d, &a, &[0.0; 6], &[0.0; 3]);
    let boxed = rebox(&models).expect("re-boxed");
    let (c, m) = linear(&boxed.models);
    for z in [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.3, -0.7, 0.2]] {
        let x: Vec<f64> = models.iter().map(|p| p.poly().eval_approx(&z)).collect();
        let y = solve(&m, &x.iter().zip(&c).map(|(a, b)| a - b).collect::<Vec<_>>()).expect("solved");
        let y0 = solve(&m, &models.iter().zip(&c).map(|(p, b)| p.poly().constant() - b).collect::<Vec<_>>()).unwrap();
        for j in 0..d {
            let predicted: f64 = y0[j] + (0..d).map(|k| boxed.frame[j * d + k] * z[k]).sum::<f64>();
            assert!((predicted - y[j]).abs() < 1e-9, "y_{j}: {predicted} against {}", y[j]);
        }
    }
}

/// No remainder: nothing to absorb.
#[test]
fn exact_models_are_left_alone() {
    let exact =
        TaylorModel::from_box(&[Interval::new(0.0, 1.0).unwrap(), Interval::new(2.0, 3.0).unwrap()], 3).unwrap();
    assert!(absorb(&exact).is_none());
}

/// Models over `2 d` variables: `P_i(z)` in the first `d` (linear `a`, one square), a
/// noise part in the last `d` (linear `b`, one cross term `z_0 e_i`) and remainders `rad`.
fn noisy_models(d: usize, a: &[f64], b: &[f64], quad: &[f64], rad: &[f64]) -> Vec<TaylorModel> {
    let unit = |v: usize, p: u32| (0..2 * d).map(|k| if k == v { p } else { 0 }).collect::<Vec<u32>>();
    (0..d)
        .map(|i| {
            let mut terms: Vec<(Vec<u32>, f64)> = vec![(vec![0; 2 * d], 0.3 * i as f64 - 0.2)];
            for k in 0..d {
                terms.push((unit(k, 1), a[i * d + k]));
                terms.push((unit(d + k, 1), b[i * d + k]));
            }
            terms.push((unit(i, 2), quad[2 * i]));
            let mut cross = unit(0, 1);
            cross[d + i] = 1;
            terms.push((cross, quad[2 * i + 1]));
            TaylorModel::from_terms(2 * d, 3, &terms).unwrap().with_remainder(Interval::new(-rad[i], rad[i]).unwrap())
        })
        .collect()
}

/// The largest `|e'_k|` over samples `P(z) + E(z, e) + j` of `models`, where `e'` solves
/// `boxed(z, e') = x` for the re-boxed models' linear part in the noise variables (their
/// part in `z` evaluated at the sample's `z`), or an error naming a sample outside.
fn largest_noise_preimage(
    models: &[TaylorModel],
    boxed: &[TaylorModel],
    rad: &[f64],
    seed: u64,
) -> Result<f64, String> {
    let d = models.len();
    let unit = |v: usize| (0..2 * d).map(|k| u32::from(k == v)).collect::<Vec<u32>>();
    let m: Vec<Vec<f64>> = boxed.iter().map(|b| (0..d).map(|k| b.poly().coefficient(&unit(d + k))).collect()).collect();
    let tol = tolerance(&m, boxed);
    let mut rng = Xorshift(seed | 1);
    let mut largest = 0.0f64;
    for sample in 0..256 {
        let corner = |k: usize| if (sample >> k) & 1 == 1 { 1.0 } else { -1.0 };
        let pick = |k: usize, rng: &mut Xorshift| if sample < 64 { corner(k % 6) } else { rng.next() };
        let w: Vec<f64> = (0..2 * d).map(|k| pick(k, &mut rng)).collect();
        let j: Vec<f64> = (0..d).map(|k| pick(k + 2 * d, &mut rng) * rad[k]).collect();
        let x: Vec<f64> = models.iter().zip(&j).map(|(p, jk)| p.poly().eval_approx(&w) + jk).collect();
        let mut at_zero = w.clone();
        at_zero[d..].fill(0.0);
        let rhs: Vec<f64> = x.iter().zip(boxed).map(|(v, b)| v - b.poly().eval_approx(&at_zero)).collect();
        let Some(e) = solve(&m, &rhs) else { return Err("singular noise frame".into()) };
        if e.iter().any(|v| v.abs() > 1.0 + tol) {
            return Err(format!("noise preimage {e:?} outside the domain (w = {w:?}, j = {j:?})"));
        }
        largest = largest.max(e.iter().fold(0.0, |a: f64, v| a.max(v.abs())));
    }
    Ok(largest)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn noise_reboxed_models_hold_every_point((d, kind, r, quad, rad, seed) in strategy()) {
        let a: Vec<f64> = (0..d * d).map(|k| 0.5 * r[(k + 1) % (d * d)]).collect();
        let b = linear_part(d, kind % 2, &r).iter().map(|v| 0.1 * v).collect::<Vec<_>>();
        let models = noisy_models(d, &a, &b, &quad, &rad);
        let boxed = rebox_noise(&models, d..2 * d);
        prop_assert!(boxed.is_some(), "not re-boxed: {models:?}");
        let boxed = boxed.unwrap();
        for (old, new) in models.iter().zip(&boxed) {
            // the part in the cell's variables is kept (all but the constant)
            for (exps, c) in old.poly().terms() {
                if exps[d..].iter().all(|p| *p == 0) && exps.iter().any(|p| *p > 0) {
                    prop_assert_eq!(new.poly().coefficient(&exps), c);
                }
            }
            for (exps, _) in new.poly().terms() {
                let noise: u32 = exps[d..].iter().sum();
                prop_assert!(noise == 0 || (noise == 1 && exps[..d].iter().all(|p| *p == 0)), "{exps:?}");
            }
            prop_assert!(new.remainder().mag() < 1e-9, "a remainder was left: {:?}", new.remainder());
        }
        let largest = largest_noise_preimage(&models, &boxed, &rad, seed);
        prop_assert!(largest.is_ok(), "{}", largest.unwrap_err());
        prop_assert!(largest.unwrap() > 0.5, "the box is far from the samples");
    }
}

/// Noise re-boxed 2 % too narrow no longer holds every point: the test above can fail.
#[test]
fn a_noise_box_shrunk_inward_is_caught() {
    let d = 3;
    let r: Vec<f64> = (0..d * d).map(|k| ((k * 7 % 5) as f64 - 2.0) / 2.0).collect();
    let rad = [0.05, 0.1, 0.02];
    let a: Vec<f64> = r.iter().map(|v| 0.5 * v).collect();
    let b: Vec<f64> = linear_part(d, 0, &r).iter().map(|v| 0.1 * v).collect();
    let models = noisy_models(d, &a, &b, &[0.01, -0.02, 0.03, 0.0, 0.01, 0.02], &rad);
    let boxed = rebox_noise(&models, d..2 * d).expect("re-boxed");
    assert!(largest_noise_preimage(&models, &boxed, &rad, 7).is_ok());
    let unit = |v: usize| (0..2 * d).map(|k| u32::from(k == v)).collect::<Vec<u32>>();
    let shrunk: Vec<TaylorModel> = boxed
        .iter()
        .map(|m| {
            let terms: Vec<(Vec<u32>, f64)> = m
                .poly()
                .terms()
                .map(|(e, c)| if (d..2 * d).any(|k| e == unit(k)) { (e, 0.98 * c) } else { (e, c) })
                .collect();
            TaylorModel::from_terms(2 * d, 3, &terms).unwrap()
        })
        .collect();
    assert!(largest_noise_preimage(&models, &shrunk, &rad, 7).is_err(), "a shrunk noise box passed");
}

/// Without noise terms or remainders there is nothing to re-box.
#[test]
fn models_without_noise_are_not_reboxed() {
    let exact = TaylorModel::from_box(&[Interval::new(0.0, 1.0).unwrap(), Interval::new(2.0, 3.0).unwrap()], 3)
        .unwrap()
        .iter()
        .map(|m| m.extend_vars(4).unwrap())
        .collect::<Vec<_>>();
    assert!(rebox_noise(&exact, 2..4).is_none());
}
