//! # fjr_ros — the ROS 2 conventions ros2-client 0.12.1 leaves to us
//!
//! | module | what |
//! |---|---|
//! | [`ros_args`] | `--ros-args` parsing: `-p`, `--params-file`, `-r` incl. `__node`/`__ns` |
//! | [`names`] | name validation, topic expansion (`~`, `{node}`) and rcl-style remapping |
//! | [`rmw`] | the middleware from `RMW_IMPLEMENTATION` (DDS or Zenoh), the Zenoh session as rmw_zenoh configures it |
//! | [`rmw_zenoh`] | fjr's Zenoh publishers on rmw_zenoh's keys, with the Jazzy type hashes |
//! | [`mw`] | a context, node, publisher and subscription on either middleware |
//! | [`context`] | a `Context` honouring `ROS_DOMAIN_ID`; a tool's own node ([`context::ToolNode`]); the QoS profiles fjr uses |
//! | [`topics`] | typed publishers/subscriptions from a ROS name and a [`fjr_msgs::RosMessage`] |
//! | [`catalogue`] | every fjr topic once: name, type, QoS (latched or not), publishers; typed endpoint helpers |
//! | [`sim_clock`] | `/clock` as `rosgraph_msgs/Clock` (ros2-client's sim time uses the wrong type) |
//! | [`node_params`] | a node's parameters: resolved from the command line, live while it runs |
//! | [`param_server`] | the six parameter services and `/parameter_events`, with full descriptors (no spinner) |
//! | [`params_bridge`] | core `ParamValue` ↔ ros2-client `ParameterValue` |
//! | [`port`] | what a node's loop needs (clock, inputs, outputs, parameters, log) as traits; the in-memory base with a manual clock |
//! | [`shell`] | the node shell both nodes share: declaration, parameters, `/diagnostics`, start/shutdown |
//! | [`resilient`] | publishers that replace their writer when a stuck reader stalls it (RustDDS) |
//! | [`realtime`] | SCHED_FIFO priority and CPU of a node's loop and DDS threads |
//! | [`wait`] | a loop's thread: sleep to a deadline, wake for each sample as it arrives |
//! | [`isolation`] | re-running DDS tests inside a loopback-only network namespace |
//!
//! A node's life, in order (both fjr nodes do this through [`shell`]):
//! ```no_run
//! # async fn f() -> anyhow::Result<()> {
//! use fjr_ros::{context, names::NodeIdentity, ros_args::RosArgs};
//! use fjr_ros::shell::{NodeDecl, NodeShell};
//! const DECL: NodeDecl = NodeDecl {
//!     name: "fjr_plant_node",
//!     params: fjr_core::config::PLANT_PARAMS,
//!     others: &[],
//!     check: |_| Ok(()),
//! };
//! let args = RosArgs::from_env()?;                        // user_args go to clap
//! let id = NodeIdentity::from_args(&args, DECL.name, "/")?;
//! let params = DECL.resolve(&args, &id)?;                 // params files, then -p; checked
//! let ctx = context::create_context()?.into();            // ROS_DOMAIN_ID (DDS)
//! let mut shell = NodeShell::new(&ctx, &DECL, id, params)?; // node, parameter services, /diagnostics
//! let mut js = shell.publisher(&fjr_ros::catalogue::JOINT_STATES)?; // name, type, QoS
//! shell.start();                                          // parameter services answer from here
//! js.publish(fjr_msgs::JointState::default());
//! shell.stop_services().await;
//! drop((js, shell));                                      // endpoints before the node
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub mod catalogue;
pub mod cdr;
pub mod cli;
pub mod context;
pub mod intra;
pub mod isolation;
pub mod logging;
pub mod mw;
pub mod names;
pub mod node_params;
pub mod param_server;
pub mod params_bridge;
pub mod port;
pub mod realtime;
pub mod resilient;
pub mod rmw;
pub mod rmw_zenoh;
pub mod ros_args;
pub mod security;
pub mod sentinel;
pub mod shell;
pub mod sim_clock;
pub mod topics;
pub mod wait;
