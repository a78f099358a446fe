//! # fjr_ros — the ROS 2 conventions ros2-client 0.12.1 leaves to us
//!
//! | module | what |
//! |---|---|
//! | [`ros_args`] | `--ros-args` parsing: `-p`, `--params-file`, `-r` incl. `__node`/`__ns` |
//! | [`names`] | name validation, topic expansion (`~`, `{node}`) and rcl-style remapping |
//! | [`context`] | a `Context` honouring `ROS_DOMAIN_ID`; the QoS profiles fjr uses |
//! | [`topics`] | typed publishers/subscriptions from a ROS name and a [`fjr_msgs::RosMessage`] |
//! | [`sim_clock`] | `/clock` as `rosgraph_msgs/Clock` (ros2-client's sim time uses the wrong type) |
//! | [`node_params`] | a node's parameters: resolved from the command line, live while it runs |
//! | [`param_server`] | the six parameter services and `/parameter_events`, with full descriptors (no spinner) |
//! | [`params_bridge`] | core `ParamValue` ↔ ros2-client `ParameterValue` |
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
//! let mut node = ctx.new_node(id.node_name()?, fjr_ros::param_server::node_options())?;
//! let js = topics::publisher::<fjr_msgs::JointState>(&mut node, &id, "joint_states", &context::state_qos())?;
//! let (store, _live, _changes) = fjr_ros::param_server::ParamStore::new(
//!     fjr_core::params::ParamSet::defaults(fjr_core::config::PLANT_PARAMS),
//!     |_| Ok(()),
//!     id.fully_qualified_name(),
//! );
//! let serving = fjr_ros::param_server::ParamServer::new(&mut node, store)?.spawn();
//! js.publish(fjr_msgs::JointState::default()).ok();
//! fjr_ros::shutdown_node((js, node), serving).await;
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub mod cli;
pub mod context;
pub mod isolation;
pub mod logging;
pub mod names;
pub mod node_params;
pub mod param_server;
pub mod params_bridge;
pub mod resilient;
pub mod ros_args;
pub mod sim_clock;
pub mod topics;

/// Ends a node cleanly: stops its parameter services (their endpoints go first), then drops the
/// node with its endpoints. ros2-client and RustDDS log errors for any other order.
///
/// fjr's nodes run no ros2-client `Spinner` (see [`param_server`] for why); what a spinner would
/// give them besides the parameter services (sim time from a wrongly typed `/clock`, matched-count
/// events) they do not use.
pub async fn shutdown_node<N>(node: N, serving: param_server::ServingHandle) {
    serving.stop().await;
    drop(node);
}
