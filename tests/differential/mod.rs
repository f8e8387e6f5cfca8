//! The differential harness shared by `tests/differential.rs` (a fixed seed, in CI) and
//! `benches/differential.rs` (any seed, many more specs): a generator of random specs
//! ([`generate`]), an independent simulator ([`sim`]) with its own network reader ([`net`]),
//! the plan-against-source comparison ([`cross`]) and the checks of the engine's answers
//! ([`run`]).
#![allow(dead_code)]

pub mod cross;
pub mod expr;
pub mod generate;
pub mod net;
pub mod rng;
pub mod run;
pub mod sim;
