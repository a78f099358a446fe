//! The `fjr` package: the launcher that runs both ROS 2 nodes in one process (used by `fjr launch`
//! and the integration tests). The offline simulator and the math live in `fjr_core`.

pub mod launch;
pub mod output;
pub mod record;
