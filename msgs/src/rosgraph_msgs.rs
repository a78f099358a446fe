//! `rosgraph_msgs`: [`Clock`], the type of `/clock` that `use_sim_time` nodes follow.

use serde::{Deserialize, Serialize};

use crate::{builtin_interfaces::Time, ros_message};

/// `rosgraph_msgs/msg/Clock`. Note: ros2-client's built-in sim time listens for a bare
/// `builtin_interfaces/Time` on `/clock`, which real ROS 2 tools never publish; use this type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Clock {
    /// The current simulated time.
    pub clock: Time,
}

ros_message!(
    Clock,
    CLOCK,
    "rosgraph_msgs",
    "Clock",
    text: "builtin_interfaces/Time clock\n",
    uses: [Time],
    hash: "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
);
