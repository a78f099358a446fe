//! `fjr replay`: a recorded rosbag2 bag fed through a node's logic offline, as fast as the CPU
//! allows, and compared with what the node did.
//!
//! - **controller** ([`controller`]): the states the controller answered (exactly those: each
//!   `fjr/torque_cmd` carries the stamp of the state it answers, [`answered`]) through
//!   the controller node's [`ControllerLogic`](fjr_controller_node::logic::ControllerLogic), its
//!   commands and mode transitions against the recorded ones. A lockstep bag replays bit for bit; so
//!   does a realtime bag that holds every answered state.
//! - **plant** ([`plant`]): the recorded applied torques and tip forces through the plant node's
//!   [`PlantLogic`](fjr_plant_node::logic::PlantLogic), its states against the recorded ones.
//!
//! | module | what |
//! |---|---|
//! | [`bag`] | the bag folder or `.mcap` file, its topics and messages, CDR decoding, topic names in a namespace |
//! | [`recorded`] | the run as the bag recorded it: states by stamp, commands, modes, the controller's terms |
//! | [`answered`] | which states the controller answered, with what: commands, the controller's states, a lockstep plant's advance |
//! | [`compare`] | the pure parts: answered states, per-joint max/RMS difference, the first period beyond the tolerance, mode transitions |
//! | [`controller`], [`plant`] | the replays |

pub mod answered;
pub mod bag;
pub mod compare;
pub mod controller;
pub mod plant;
pub mod recorded;

/// A stamp in nanoseconds (the plant's state stamps, which the commands repeat).
pub type Stamp = i64;

pub use bag::{Bag, BagError};
pub use recorded::{RecordedState, Recording, StateSource};
