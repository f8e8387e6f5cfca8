//! Unit tests of the engine's pieces: windows, gridding, the ReLU relaxation.

use super::cell::splittable;
use super::lower::{relu, saturate};
use super::partition::grid;
use super::{MAX_RAISED_MONOMIALS, safe_windows};
use crate::check::bounds::decimal;
use crate::check::model::{Bounds, Range, switch_pick};
use crate::numeric::taylor::monomial_count;
use crate::numeric::{Interval, TaylorModel};

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi).expect("ordered")
}

#[test]
fn windows_are_the_gaps_between_bad_ranges_open_at_their_ends() {
    let w = safe_windows(iv(0.0, 10.0), &[iv(3.0, 4.0), iv(3.5, 5.5), iv(-1.0, 0.5), iv(12.0, 13.0)]);
    // A bad interval's end may itself be bad: the window stops one double short of it.
    assert_eq!(w, vec![[0.5f64.next_up(), 3.0f64.next_down()], [5.5f64.next_up(), 10.0]]);
    assert_eq!(safe_windows(iv(0.0, 1.0), &[iv(-1.0, 2.0)]), Vec::<[f64; 2]>::new());
    assert_eq!(safe_windows(iv(0.0, 1.0), &[]), vec![[0.0, 1.0]]);
    // A bad point at the range's end leaves the rest; one at its start, the rest after it.
    assert_eq!(safe_windows(iv(0.0, 1.0), &[iv(1.0, 1.0)]), vec![[0.0, 1.0f64.next_down()]]);
    assert_eq!(safe_windows(iv(0.0, 1.0), &[iv(0.0, 0.0)]), vec![[0.0f64.next_up(), 1.0]]);
}

#[test]
fn saturation_at_a_decimal_bound_holds_the_exact_decimal() {
    // `input u in [0, 0.1]`: the double 0.1 is above the decimal 0.1, so a saturated
    // input must reach below it (the old saturation clamped to the double exactly).
    let tenth = decimal("0.1", 0.1);
    let bounds = Range { lo: Bounds::point(0.0), hi: tenth };
    let u = TaylorModel::constant(1, 4, Interval::point(1.0)).expect("model");
    let s = saturate(&u, &bounds).expect("saturate").bound();
    assert!(s.lo() <= tenth.lo && s.hi() >= tenth.hi, "{s:?} must hold the decimal 0.1");
    assert!(s.width_up() <= 2.0 * (tenth.hi - tenth.lo), "{s:?} is the decimal's interval, no wider");
}

#[test]
fn a_saturated_input_is_clipped_to_its_bounds() {
    // u = 10 z on [-1, 1] saturated to [-1, 1]: the relaxation alone spans far more.
    let u = TaylorModel::from_terms(1, 4, &[(vec![1], 10.0)]).expect("model");
    let s = saturate(&u, &Range { lo: Bounds::point(-1.0), hi: Bounds::point(1.0) }).expect("saturate").bound();
    assert!(s.lo() >= -1.0 && s.hi() <= 1.0, "{s:?}");
}

#[test]
fn the_network_list_index_rounds_exactly() {
    let below_half = 0.5 - 5.551_115_123_125_783e-17; // 0.5 - 2^-54
    assert_eq!(switch_pick(below_half, 3), 0, "0.5 - 2^-54 is nearer 0");
    assert_eq!(switch_pick(0.5, 3), 1, "halves round up");
    assert_eq!(switch_pick(-0.5, 3), 0);
    assert_eq!(switch_pick(1.5 - f64::EPSILON, 3), 1);
    assert_eq!(switch_pick(7.2, 3), 2, "clamped to the list");
    assert_eq!(switch_pick(f64::NAN, 3), 0);
}

#[test]
fn a_decimal_point_is_not_split() {
    let tenth = decimal("0.1", 0.1);
    assert!(!splittable(Interval::from_bounds(tenth.lo, tenth.hi)), "`t = 0.1` is a point");
    assert!(!splittable(Interval::point(3.0)));
    assert!(splittable(iv(0.0, 1e-9)));
    assert!(splittable(iv(1e6, 1e6 + 1e-3)));
}

#[test]
fn a_grid_covers_every_box_and_keeps_gaps() {
    let a = vec![iv(0.0, 1.0), iv(0.0, 0.3)];
    let b = vec![iv(2.0, 3.0), iv(0.7, 1.0)];
    let boxes = vec![(a.clone(), a.clone()), (b.clone(), b.clone())];
    let cells = grid(&boxes, &[4, 4]);
    // The empty middle of the hull [0, 3] x [0, 1] is not covered.
    assert!(cells.iter().all(|(c, _)| !(c[0].lo() > 1.0 && c[0].hi() < 2.0)));
    assert!(cells.len() < 16);
    // Every point of every box lies in some cell.
    for (bx, _) in &boxes {
        for i in 0..=10 {
            for j in 0..=10 {
                let p = [
                    bx[0].lo() + (bx[0].hi() - bx[0].lo()) * i as f64 / 10.0,
                    bx[1].lo() + (bx[1].hi() - bx[1].lo()) * j as f64 / 10.0,
                ];
                assert!(cells.iter().any(|(c, _)| c[0].contains(p[0]) && c[1].contains(p[1])), "{p:?} is in no cell");
            }
        }
    }
}

#[test]
fn the_relu_relaxation_encloses_relu() {
    // x(z) = 0.3 + 2 z on [-1, 1]: the range [-1.7, 2.3] straddles 0.
    let x = TaylorModel::from_terms(1, 4, &[(vec![0], 0.3), (vec![1], 2.0)]).expect("model");
    let r = relu(&x).expect("relu");
    let s = saturate(&x, &Range { lo: Bounds::point(-1.0), hi: Bounds::point(1.0) }).expect("saturate");
    for k in 0..=200 {
        let z = -1.0 + k as f64 / 100.0;
        let v = 0.3 + 2.0 * z;
        assert!(r.eval_point(&[z]).contains(v.max(0.0)), "relu at z = {z}");
        assert!(s.eval_point(&[z]).contains(v.clamp(-1.0, 1.0)), "saturate at z = {z}");
    }
}

/// The monomial counts that decide where the raised order is a rung: QUAD's 12 states and
/// time are past the bound at order 5, 9 states are not.
#[test]
fn the_raised_order_is_a_rung_where_its_models_are_small() {
    let count = |n: usize, k: u32| monomial_count(n, k, usize::MAX);
    assert_eq!(count(13, 4), 2380);
    assert_eq!(count(13, 5), 8568);
    assert_eq!(count(7, 5), 792);
    assert_eq!(count(3, 0), 1);
    assert_eq!(monomial_count(13, 5, MAX_RAISED_MONOMIALS + 1), MAX_RAISED_MONOMIALS + 1);
    assert!(count(13, 5) > MAX_RAISED_MONOMIALS && count(10, 5) <= MAX_RAISED_MONOMIALS);
}
