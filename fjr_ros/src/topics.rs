//! Typed publisher/subscription creation from a ROS name, for any [`RosMessage`].
//!
//! ros2-client needs three steps (`Name`, `create_topic` with a `MessageTypeName`, then
//! `create_publisher`/`create_subscription`); these helpers take the message type's name from
//! [`RosMessage`] and the topic name through [`NodeIdentity`] (expansion + remapping), so a node
//! never hard-codes a DDS type string or skips remapping.

use crate::mw::{Node, Publisher, Subscription};
use fjr_msgs::RosMessage;
use ros2_client::QosProfile;
use serde::{de::DeserializeOwned, Serialize};

use crate::names::{NodeIdentity, ResolveError};

/// Creating a topic endpoint failed.
#[derive(Debug, thiserror::Error)]
pub enum TopicError {
    /// The name did not resolve.
    #[error(transparent)]
    Name(#[from] ResolveError),
    /// DDS refused.
    #[error("creating {what} on '{topic}' ({ty}): {source}")]
    Dds {
        /// "publisher" or "subscription".
        what: &'static str,
        /// Final topic name.
        topic: String,
        /// ROS type name.
        ty: String,
        /// Cause.
        source: ros2_client::CreateError,
    },
}

pub use crate::mw::message_type_name;

/// A publisher of `T` on the absolute topic `abs` (already resolved) with `qos`.
pub fn publisher_abs<T: RosMessage + Serialize>(
    node: &mut Node,
    abs: &str,
    qos: &QosProfile,
) -> Result<Publisher<T>, TopicError> {
    let name = crate::names::to_ros2_name(abs)?;
    node.create_publisher(&name, abs, qos)
        .map_err(|source| TopicError::Dds {
            what: "publisher",
            topic: abs.to_owned(),
            ty: T::ros_type_name(),
            source,
        })
}

/// A subscription to `T` on the absolute topic `abs` (already resolved) with `qos`.
pub fn subscription_abs<T: RosMessage + DeserializeOwned + Send + 'static>(
    node: &mut Node,
    abs: &str,
    qos: &QosProfile,
) -> Result<Subscription<T>, TopicError> {
    let name = crate::names::to_ros2_name(abs)?;
    node.create_subscription(&name, abs, qos)
        .map_err(|source| TopicError::Dds {
            what: "subscription",
            topic: abs.to_owned(),
            ty: T::ros_type_name(),
            source,
        })
}

/// A publisher of `T` on `topic` as resolved for `id` (relative, private `~/x` or absolute).
pub fn publisher<T: RosMessage + Serialize>(
    node: &mut Node,
    id: &NodeIdentity,
    topic: &str,
    qos: &QosProfile,
) -> Result<Publisher<T>, TopicError> {
    let abs = id.resolve(topic).map_err(ResolveError::from)?;
    publisher_abs(node, &abs, qos)
}

/// A subscription to `T` on `topic` as resolved for `id`.
pub fn subscription<T: RosMessage + DeserializeOwned + Send + 'static>(
    node: &mut Node,
    id: &NodeIdentity,
    topic: &str,
    qos: &QosProfile,
) -> Result<Subscription<T>, TopicError> {
    let abs = id.resolve(topic).map_err(ResolveError::from)?;
    subscription_abs(node, &abs, qos)
}

/// Who published a received sample: its writer's DDS participant, the GUID prefix (the first 12
/// bytes of the ROS gid). A node that replaces its writer (`ResilientPublisher`, after a stuck
/// reader) stays the same publisher; another process is another one.
pub fn publisher_of(info: &ros2_client::MessageInfo) -> u128 {
    publisher_id(&info.publisher_gid())
}

/// The publisher identity of the writer with ROS gid `gid` (see [`publisher_of`]).
pub fn publisher_id(gid: &ros2_client::Gid) -> u128 {
    let mut b = [0u8; 16];
    b[4..].copy_from_slice(&gid.as_bytes()[..12]);
    u128::from_be_bytes(b)
}

/// One received sample, converted and validated by `convert`, or why it was refused (an unreadable
/// sample counts as refused too).
pub fn accept<M, T, E: std::fmt::Display>(
    sample: ros2_client::ReadResult<(M, ros2_client::MessageInfo)>,
    convert: impl FnOnce(&M) -> Result<T, E>,
) -> Result<T, String> {
    let (m, _) = sample.map_err(|e| format!("unreadable sample: {e:?}"))?;
    convert(&m).map_err(|e| e.to_string())
}

/// Takes the next pending message of `sub` without blocking, converted as [`accept`] gives it;
/// None when there is none.
pub fn take_one<M: 'static + DeserializeOwned + Send, T, E: std::fmt::Display>(
    sub: &Subscription<M>,
    convert: impl FnOnce(&M) -> Result<T, E>,
) -> Option<Result<T, String>> {
    match sub.take() {
        Ok(None) => None,
        Ok(Some(sample)) => Some(accept(Ok(sample), convert)),
        Err(e) => Some(accept(Err(e), convert)),
    }
}

/// Takes every pending message of `sub` without blocking and hands each to `on`, as [`accept`]
/// gives it. A loop that must never wait drains its inputs this way once per period.
pub fn take_all<M: 'static + DeserializeOwned + Send, T, E: std::fmt::Display>(
    sub: &Subscription<M>,
    convert: impl Fn(&M) -> Result<T, E>,
    mut on: impl FnMut(Result<T, String>),
) {
    while let Some(r) = take_one(sub, &convert) {
        on(r);
    }
}

/// The next pending sample of `sub` as a loop's port hands it on: the message with its publisher
/// ([`publisher_of`]), or why it could not be read; None when there is none.
pub fn received<M: 'static + DeserializeOwned + Send>(
    sub: &Subscription<M>,
) -> Option<crate::port::Received<M>> {
    match sub.take() {
        Ok(None) => None,
        Ok(Some((m, info))) => Some(crate::port::Received::ok(m, publisher_of(&info))),
        Err(e) => Some(crate::port::Received {
            msg: Err(format!("unreadable sample: {e:?}")),
            publisher: 0,
        }),
    }
}
