//! `fjr_plant_node`: simulates the 2-link flexible joint robot and speaks ROS 2.
//!
//! | module | what | transport |
//! |---|---|---|
//! | [`logic`] | what torque to apply: brake, watchdog, injected wrenches, rejected messages | none |
//! | [`schedule`] | when to step, per clock mode: deadlines, the lockstep handshake, following `/clock` | none |
//! | [`latency`] | state-to-command latency and missed periods: fixed-size histograms | none |
//! | [`diagnostics`] | the `/diagnostics` status and its loop statistics | none |
//! | [`node`] | the DDS shell: topics and the loop of each clock mode, wiring the three above | DDS |
#![warn(missing_docs)]

pub mod diagnostics;
pub mod latency;
pub mod logic;
pub mod node;
pub mod port;
pub mod run;
pub mod schedule;
