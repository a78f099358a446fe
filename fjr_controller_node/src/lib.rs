//! `fjr_controller_node`: runs the unified controller (or a baseline) on each state it receives.
//!
//! | module | what | transport |
//! |---|---|---|
//! | [`logic`] | assembling measurements by stamp, answering each state once, staleness, retuning | none |
//! | [`diagnostics`] | the `/diagnostics` status and publish-time statistics | none |
//! | [`node`] | the DDS shell: topics and the answer loop, wiring the two above | DDS |
#![warn(missing_docs)]

pub mod diagnostics;
pub mod logic;
pub mod node;
pub mod port;
pub mod run;
