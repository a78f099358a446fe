//! # fjr_ros — the ROS 2 conventions ros2-client 0.12.1 leaves to us
//!
//! | module | what |
//! |---|---|
//! | [`ros_args`] | `--ros-args` parsing: `-p`, `--params-file`, `-r` incl. `__node`/`__ns` |
//! | [`names`] | name validation, topic expansion (`~`, `{node}`) and rcl-style remapping |
//! | [`context`] | a `Context` honouring `ROS_DOMAIN_ID`; the QoS profiles fjr uses |
//! | [`topics`] | typed publishers/subscriptions from a ROS name and a [`fjr_msgs::RosMessage`] |
//! | [`sim_clock`] | `/clock` as `rosgraph_msgs/Clock` (ros2-client's sim time uses the wrong type) |
//! | [`params_bridge`] | core `ParamValue` ↔ ros2-client `ParameterValue`, declaration/validation glue |
//! | [`resilient`] | publishers that replace their writer when a stuck reader stalls it (RustDDS) |
//! | [`isolation`] | re-running DDS tests inside a loopback-only network namespace |
//!
//! A node's start-up, in order:
//! ```no_run
//! # async fn f() -> anyhow::Result<()> {
//! use fjr_ros::{context, names::NodeIdentity, ros_args::RosArgs, topics};
//! let args = RosArgs::from_env()?;                       // user_args go to clap
//! let id = NodeIdentity::from_args(&args, "fjr_plant_node", "/")?;
//! let ctx = context::create_context()?;                  // ROS_DOMAIN_ID
//! let mut node = ctx.new_node(id.node_name()?, ros2_client::NodeOptions::new())?;
//! let js = topics::publisher::<fjr_msgs::JointState>(&mut node, &id, "joint_states", &context::state_qos())?;
//! tokio::spawn(node.spinner()?.spin());                  // parameter services, graph
//! js.publish(fjr_msgs::JointState::default()).ok();
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub mod cli;
pub mod context;
pub mod isolation;
pub mod logging;
pub mod names;
pub mod node_params;
pub mod params_bridge;
pub mod resilient;
pub mod ros_args;
pub mod sim_clock;
pub mod topics;

/// Ends a node cleanly: drops it (endpoints first, then the node, which signals its spinner to stop)
/// and waits for the spinner task, so the spinner's own readers go before the Context does.
/// ros2-client and RustDDS log errors for any other order.
pub async fn shutdown_node<N>(
    node: N,
    spinner: tokio::task::JoinHandle<Result<(), ros2_client::CreateError>>,
) {
    drop(node);
    let _ = tokio::time::timeout(std::time::Duration::from_secs(2), spinner).await;
}
