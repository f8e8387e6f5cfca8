//! hnnc: a specification language and compiler for proving neural-network planners safe.
//!
//! One pipeline, one direction: source text -> [`syntax`] -> [`check`] -> [`plan`].
//! Diagnostics from every stage go through [`diag`].

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod check;
pub mod diag;
pub mod driver;
pub mod engine;
pub mod lsp;
pub mod nn;
pub mod numeric;
pub mod plan;
pub mod report;
pub mod sim;
pub mod syntax;
pub mod train;
