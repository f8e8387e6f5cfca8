//! The differential harness shared by `tests/differential.rs` (a fixed seed, in CI) and
//! `benches/differential.rs` (any seed, many more specs): a generator of random specs
//! ([`generate`], with [`expr`] trees, [`net`] files and the [`rng`]), an independent
//! simulator of plans ([`sim`]), the plan-against-source comparison ([`cross`]), the
//! checks of the engine's answers ([`run`]), and specs whose exact answer sits on a set's
//! boundary ([`boundary`]).
//!
//! What a generated spec may hold (each drawn at random, sizes kept small):
//! - plant: 1-3 continuous states, clocks (`der t = 1`, a second clock with another start),
//!   discrete states (`der g = 0` set by updates, `der m = 0` the planner's memory); `der`
//!   affine with inputs, products, `sin`, `cos`, squares, a parameter `k in [a, b]`, a named
//!   constant; inputs saturated at decimal bounds (`in [-0.3, 0.45]`) or not;
//! - networks: hnnc JSON, 1-2 hidden layers of 2-4 ReLU / tanh / sigmoid neurons, linear or
//!   tanh outputs, sometimes input offsets / scales and output scales;
//! - planners (period 0.1-0.5 s, decimal or not): single, or hierarchical with rules over a
//!   network's output(s) and the states, `argmax` over a network, a network list
//!   `[n0, n1, n2][m](args) argmax` with resets of `m` (halves, `1 - m`, `m + 0.5`, values
//!   beyond the list), expert rules (`behavior rule(..)` and `behavior { .. }`); triggers
//!   `once`, `every`, `on update`, none, and block overrides; control laws with `+ - * /`,
//!   `abs`, `min` / `max` of 2 to 4 arguments, `clamp`, `if .. then .. elseif .. else`,
//!   networks (also multi-output, also in conditions), `tanh`, `exp`, `sqrt`, powers,
//!   parameters, constants, resets of discrete states;
//! - scenarios: initial intervals with 2-3 decimals and decimal points (`x = 0.1`); 1-3
//!   timed updates, several at one step (source order matters: `g = 1` then `g = g * 3`),
//!   at the first step, simultaneous swaps; 2-8 control steps; unsafe sets (half-spaces,
//!   bands, `abs(..) <= c`, conjunctions with a clock or a discrete state, strict and
//!   closed, a parameter in a bound), goals, reach obligations, windows and expected windows,
//!   all placed from a probe simulation of the draft so that verdicts mix;
//! - verify blocks: 1-3 per spec, `samples`, `method interval / taylor(order n)`,
//!   `method M for n1, n2` (a method of their own for some of the planner's networks),
//!   `partition`, `time limit`, `trigger` overrides, `expect`.

#![allow(dead_code)]

pub mod boundary;
pub mod cross;
pub mod expr;
pub mod generate;
pub mod net;
pub mod rng;
pub mod run;
pub mod sim;
