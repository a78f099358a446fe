//! # fjr_sweep — many runs of fjr's offline closed loop
//!
//! A control engineer's questions are asked over many runs: is the loop stable for this joint
//! stiffness, how far may the gains move, where do the paper's sufficient conditions Eqs.(46),
//! (47), (57) hold against where the loop really settles? This crate answers them at the core's
//! speed, for `fjr sweep` and for the Python module `fjr` alike (both call it, so both give the
//! same rows).
//!
//! | module | what |
//! |---|---|
//! | [`params`] | one run's parameters: params files and `NODE:NAME:=VALUE` overrides, resolved as `fjr sim` resolves them (the same errors, word for word) |
//! | [`metrics`] | the metrics of a run accumulated period by period, equal to `fjr_core::metrics::compute` without storing the samples |
//! | [`run`] | one run judged: metrics, motor energy, the gain checker's verdict |
//! | [`spec`] | the sweep spec (YAML): parsing, validation (errors name the field), grid and seeded Monte Carlo expansion |
//! | [`row`] | one result row and its CSV text |
//! | [`journal`] | the result file written incrementally, resumed after an interruption, complete only when renamed |
//! | [`engine`] | the runs of a sweep on a rayon pool, with progress and a stop hook |
//!
//! Monte Carlo draws come from a counter-based generator (SplitMix64 of the seed, the run index and
//! the parameter index): run i's values depend on nothing but (seed, i), so any subset of runs —
//! a resumed sweep, one Dask task's chunk — draws exactly what the whole sweep would. A stream RNG
//! crate (rand_chacha) would have to be skipped ahead per run for that, and adds dependencies.
#![warn(missing_docs)]

pub mod engine;
pub mod journal;
pub mod metrics;
pub mod params;
pub mod row;
pub mod run;
pub mod spec;

pub use spec::{Spec, SpecError};
