//! Unit tests of the engine's pieces: windows, gridding, the ReLU relaxation.

use super::lower::{relu, saturate};
use super::partition::grid;
use super::safe_windows;
use crate::numeric::{Interval, TaylorModel};

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi).expect("ordered")
}

#[test]
fn windows_are_the_gaps_between_bad_ranges() {
    let w = safe_windows(iv(0.0, 10.0), &[iv(3.0, 4.0), iv(3.5, 5.5), iv(-1.0, 0.5), iv(12.0, 13.0)]);
    assert_eq!(w, vec![[0.5, 3.0], [5.5, 10.0]]);
    assert_eq!(safe_windows(iv(0.0, 1.0), &[iv(-1.0, 2.0)]), Vec::<[f64; 2]>::new());
    assert_eq!(safe_windows(iv(0.0, 1.0), &[]), vec![[0.0, 1.0]]);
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
    let s = saturate(&x, -1.0, 1.0).expect("saturate");
    for k in 0..=200 {
        let z = -1.0 + k as f64 / 100.0;
        let v = 0.3 + 2.0 * z;
        assert!(r.eval_point(&[z]).contains(v.max(0.0)), "relu at z = {z}");
        assert!(s.eval_point(&[z]).contains(v.clamp(-1.0, 1.0)), "saturate at z = {z}");
    }
}
