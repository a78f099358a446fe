//! The `fjr` package: what the `fjr` binary and the integration tests share.
//!
//! | module | what |
//! |---|---|
//! | [`launch`] | both ROS 2 nodes in one process with a monitor node that reports to a [`launch::LaunchObserver`] (`fjr launch` prints, tests/dds.rs asserts) |
//! | [`record`] | the rosbag2 MCAP recorder (`fjr record`): schema, metadata, writer, recorder |
//! | [`output`] | CSV (one column table), plots and printed reports |
//! | [`replay`] | `fjr replay`: a rosbag2 bag read back and fed through a node's logic |
//!
//! The binary's subcommands are in `src/cmd/` (one module each) behind `src/main.rs` (clap and
//! dispatch); the two node executables are in `src/bin/`. The math lives in `fjr_core`.

pub mod launch;
pub mod output;
pub mod record;
pub mod replay;
