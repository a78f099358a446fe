//! `fjr_controller_node`: runs the unified controller (or a baseline) on each state it receives.
//!
//! [`logic`] is the node's behaviour without transport (testable offline); [`node`] is the thin DDS
//! shell: parameters, topics, the answer loop, diagnostics.
#![warn(missing_docs)]

pub mod logic;
pub mod node;
