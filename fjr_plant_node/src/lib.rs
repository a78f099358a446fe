//! `fjr_plant_node`: simulates the 2-link flexible joint robot and speaks ROS 2.
//!
//! [`logic`] is the node's behaviour without transport (testable offline); [`node`] is the thin DDS
//! shell: parameters, topics, the realtime and lockstep loops, diagnostics.
#![warn(missing_docs)]

pub mod logic;
pub mod node;
