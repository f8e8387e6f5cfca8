//! Benchmarks: Taylor-model multiplication and single flowpipe steps.

use divan::Bencher;
use hnnc::numeric::{Expr, FlowSettings, Input, Interval, TaylorModel, flowpipe};

fn main() {
    divan::main();
}

/// A dense model of the given order: `(1 + sum z_i / 2)^order` truncated, plus a remainder.
fn dense(nvars: usize, order: u32) -> TaylorModel {
    let boxes: Vec<Interval> =
        (0..nvars).map(|i| Interval::new(0.5 + 0.1 * i as f64, 0.7 + 0.1 * i as f64).unwrap()).collect();
    let x = TaylorModel::from_box(&boxes, order).unwrap();
    let mut s = x[0].clone();
    for xi in &x[1..] {
        s = s.add(xi).unwrap();
    }
    s.compose(hnnc::numeric::Univariate::Exp).unwrap()
}

/// Variable count and order of a multiplied model.
#[derive(Clone, Copy)]
struct Shape {
    vars: usize,
    order: u32,
}

impl std::fmt::Display for Shape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "vars={} order={}", self.vars, self.order)
    }
}

fn shapes() -> Vec<Shape> {
    (2..=6).flat_map(|vars| (2..=6).map(move |order| Shape { vars, order })).collect()
}

#[divan::bench(args = shapes())]
fn tm_mul(bencher: Bencher, shape: Shape) {
    let a = dense(shape.vars, shape.order);
    let b = dense(shape.vars, shape.order).mul_scalar(0.5);
    bencher.bench(|| divan::black_box(&a).mul(divan::black_box(&b)));
}

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi).unwrap()
}

#[divan::bench(sample_count = 20, args = [0, 3])]
fn reachnn_b1_step_0_2s(bencher: Bencher, hull_ldb_iterations: usize) {
    // x0' = x1, x1' = u x1^2 - x0, u in [-0.1, 0.1]
    let init = TaylorModel::from_box(&[iv(0.8, 0.9), iv(0.5, 0.6)], 5).unwrap();
    let rhs = vec![Expr::state(1), Expr::input(0) * Expr::state(1).pow(2) - Expr::state(0)];
    let u = [Input::Interval(iv(-0.1, 0.1))];
    let s = FlowSettings { order: 5, max_step: 0.1, hull_ldb_iterations, ..FlowSettings::default() };
    bencher.bench(|| flowpipe(&rhs, &init, &u, &[], 0.2, &s).unwrap());
}

#[divan::bench(sample_count = 20, args = [0, 3])]
fn left_turn_step_0_5s(bencher: Bencher, hull_ldb_iterations: usize) {
    // p1' = v1, v1' = u, tau_min' = 0, tau_max' = 0, t' = 1, u in [-5, 3]
    let init =
        TaylorModel::from_box(&[iv(-1.0, 1.0), iv(4.0, 5.0), iv(1.0, 1.5), iv(2.0, 2.5), iv(0.0, 0.0)], 4).unwrap();
    let rhs = vec![Expr::state(1), Expr::input(0), Expr::constant(0.0), Expr::constant(0.0), Expr::constant(1.0)];
    let u = [Input::Interval(iv(-5.0, 3.0))];
    let s = FlowSettings { order: 4, max_step: 0.5, hull_ldb_iterations, ..FlowSettings::default() };
    bencher.bench(|| flowpipe(&rhs, &init, &u, &[], 0.5, &s).unwrap());
}
