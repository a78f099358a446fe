//! The middleware a node runs on, chosen at start the ROS way (`RMW_IMPLEMENTATION`, see
//! [`crate::rmw`]): RustDDS or Zenoh (rmw_zenoh's protocol), both through ros2-client, in one
//! build.
//!
//! ros2-client's two backends are two sets of types (`ros2_client::dds::Node`,
//! `ros2_client::zenoh::Node`, …) with the same shape. fjr's nodes hold these enums instead, so a
//! node, its loop and its port are written once; what differs between the middlewares (the
//! sentinel's graph, the parameter services' endpoints, DDS Security) matches on the variant where
//! it is made.
//!
//! A Zenoh subscription to a latched (transient-local) topic is fjr's
//! ([`crate::rmw_zenoh::LatchedSubscription`]), which asks the publishers' caches for the value
//! they hold, as rmw_zenoh does; other Zenoh subscriptions are ros2-client's.
//!
//! A Zenoh subscription has no file descriptor for the loop's wait: [`Subscription::register`]
//! gives it a forwarding thread that hands each sample on through an [`crate::intra`] inbox, whose
//! waker is on the same wait as the DDS readers'.

use crate::intra::{self, Inbox};
use crate::rmw_zenoh::{EntityIds, LatchedSubscription, ZenohPublisher};
use crate::wait::ReadyWait;
use fjr_msgs::RosMessage;
use ros2_client::qos::Durability;
use ros2_client::{
    CreateError, MessageInfo, MessageTypeName, Name, NodeName, NodeOptions, QosProfile, ReadError,
    ReadResult, WriteResult,
};
use serde::{de::DeserializeOwned, Serialize};
use std::fmt;

/// The ros2-client type name of `T`.
pub fn message_type_name<T: RosMessage>() -> MessageTypeName {
    MessageTypeName::new(T::PACKAGE, T::NAME)
}

/// Which middleware.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Middleware {
    /// RustDDS (interoperates with Fast DDS, Cyclone DDS, Connext: `rmw_fastrtps_cpp` and the
    /// other DDS RMWs).
    Dds,
    /// Zenoh with rmw_zenoh's key expressions, liveliness tokens and attachments
    /// (`rmw_zenoh_cpp`).
    Zenoh,
}

impl Middleware {
    /// Its name in logs and errors.
    pub fn as_str(self) -> &'static str {
        match self {
            Middleware::Dds => "DDS",
            Middleware::Zenoh => "Zenoh",
        }
    }
}

impl fmt::Display for Middleware {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A ROS 2 context on one middleware (cheap to clone: a shared handle).
#[derive(Clone)]
pub enum Context {
    /// A RustDDS participant.
    Dds(ros2_client::dds::Context),
    /// A Zenoh session.
    Zenoh(ZenohContext),
}

/// A Zenoh context and the count of the nodes made in it.
///
/// fjr's Zenoh publishers ([`crate::rmw_zenoh`]) carry their node's id in their graph tokens, the
/// id ros2-client's node gave its own (`NN`) token. ros2-client numbers a context's nodes 0, 1, …
/// in the order they are made and does not say the number; every node of this context is made
/// here, so the count is that number (checked by the graph tests: fjr's publishers show under
/// their node, and no node twice).
#[derive(Clone)]
pub struct ZenohContext {
    ctx: ros2_client::zenoh::Context,
    nodes: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl ZenohContext {
    /// The context `ctx`, in which no node has been made yet.
    pub fn new(ctx: ros2_client::zenoh::Context) -> Self {
        Self {
            ctx,
            nodes: Default::default(),
        }
    }

    /// ros2-client's context.
    pub fn inner(&self) -> &ros2_client::zenoh::Context {
        &self.ctx
    }
}

impl From<ros2_client::dds::Context> for Context {
    fn from(c: ros2_client::dds::Context) -> Self {
        Context::Dds(c)
    }
}

impl Context {
    /// Its middleware.
    pub fn middleware(&self) -> Middleware {
        match self {
            Context::Dds(_) => Middleware::Dds,
            Context::Zenoh(_) => Middleware::Zenoh,
        }
    }

    /// A node `name` with `options`.
    pub fn new_node(&self, name: NodeName, options: NodeOptions) -> Result<Node, String> {
        match self {
            Context::Dds(c) => c
                .new_node(name, options)
                .map(Node::Dds)
                .map_err(|e| e.to_string()),
            Context::Zenoh(z) => {
                let node_id = z.nodes.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let node = z.ctx.new_node(name, options).map_err(|e| e.to_string())?;
                let ids = EntityIds {
                    domain: z.ctx.domain_id(),
                    zid: z.ctx.session().zid().to_string(),
                    node_id,
                    entity_id: 0,
                    namespace: node.name().namespace().to_owned(),
                    node: node.name().base_name().to_owned(),
                };
                Ok(Node::Zenoh(ZenohNode {
                    node,
                    session: z.ctx.clone(),
                    ids,
                    entities: 0,
                }))
            }
        }
    }
}

/// A ROS 2 node on one middleware.
// A node is made once per node: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
pub enum Node {
    /// On DDS.
    Dds(ros2_client::dds::Node),
    /// On Zenoh.
    Zenoh(ZenohNode),
}

/// A Zenoh node: ros2-client's (its graph token, its subscriptions, its log), and where fjr's
/// publishers of it sit in the graph.
pub struct ZenohNode {
    node: ros2_client::zenoh::Node,
    session: ros2_client::zenoh::Context,
    ids: EntityIds,
    /// fjr's own entities made so far (publishers, latched subscriptions).
    entities: u64,
}

impl ZenohNode {
    /// ros2-client's node.
    pub fn inner(&self) -> &ros2_client::zenoh::Node {
        &self.node
    }

    /// The graph ids of the node's next entity of fjr's own.
    fn next_ids(&mut self) -> EntityIds {
        let entity_id = OWN_ENTITY_IDS + self.entities;
        self.entities += 1;
        EntityIds {
            entity_id,
            ..self.ids.clone()
        }
    }
}

/// Entity ids of fjr's publishers and latched subscriptions start here, clear of ros2-client's
/// (0, 1, … per node).
const OWN_ENTITY_IDS: u64 = 1 << 32;

impl Node {
    /// A publisher of `M` on the absolute topic `abs` (ROS name `name`), offering `qos`.
    pub fn create_publisher<M: RosMessage + Serialize>(
        &mut self,
        name: &Name,
        abs: &str,
        qos: &QosProfile,
    ) -> Result<Publisher<M>, CreateError> {
        match self {
            Node::Dds(n) => {
                let topic = n.create_topic(name, message_type_name::<M>(), qos)?;
                n.create_publisher(&topic, Some(qos.clone()))
                    .map(Publisher::Dds)
            }
            Node::Zenoh(z) => {
                let ids = z.next_ids();
                ZenohPublisher::new(z.session.session(), &ids, abs, qos)
                    .map(Publisher::Zenoh)
                    .map_err(|e| CreateError::Middleware {
                        reason: e.to_string(),
                    })
            }
        }
    }

    /// A subscription to `M` on the absolute topic `abs` (ROS name `name`), asking for `qos`.
    pub fn create_subscription<M: RosMessage + DeserializeOwned + Send + 'static>(
        &mut self,
        name: &Name,
        abs: &str,
        qos: &QosProfile,
    ) -> Result<Subscription<M>, CreateError> {
        let ty = message_type_name::<M>();
        match self {
            Node::Dds(n) => {
                let topic = n.create_topic(name, ty, qos)?;
                n.create_subscription(&topic, Some(qos.clone()))
                    .map(Subscription::Dds)
            }
            Node::Zenoh(z) if qos.durability == Durability::TransientLocal => {
                let ids = z.next_ids();
                LatchedSubscription::new(z.session.session(), &ids, abs, qos)
                    .map(|s| Subscription::Zenoh(ZenohReader::Direct(ZenohSub::Latched(s))))
                    .map_err(|e| CreateError::Middleware {
                        reason: e.to_string(),
                    })
            }
            Node::Zenoh(ZenohNode { node: n, .. }) => {
                let topic = n.create_topic(name, ty, qos);
                n.create_subscription(&topic, Some(qos.clone()))
                    .map(|s| Subscription::Zenoh(ZenohReader::Direct(ZenohSub::Plain(s))))
            }
        }
    }
}

/// A publisher on one middleware.
pub enum Publisher<M: Serialize> {
    /// A DDS writer.
    Dds(ros2_client::dds::Publisher<M>),
    /// A Zenoh publisher on rmw_zenoh's key for `M`'s type hash.
    Zenoh(ZenohPublisher<M>),
}

impl<M: RosMessage + Serialize> Publisher<M> {
    /// Publishes `msg` (without blocking on DDS with `WhenFull::Fail`, see
    /// [`crate::context::state_qos`]).
    pub fn publish(&self, msg: M) -> WriteResult<(), M> {
        match self {
            Publisher::Dds(p) => p.publish(msg),
            Publisher::Zenoh(p) => p.publish(msg),
        }
    }

    /// Its ROS gid, as receivers see it in their [`MessageInfo`].
    pub fn gid(&self) -> ros2_client::Gid {
        match self {
            Publisher::Dds(p) => p.gid(),
            Publisher::Zenoh(p) => p.gid(),
        }
    }
}

/// A subscription on one middleware.
// Made once per topic: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
pub enum Subscription<M: DeserializeOwned> {
    /// A DDS reader (a mio source of its own).
    Dds(ros2_client::dds::Subscription<M>),
    /// A Zenoh subscriber.
    Zenoh(ZenohReader<M>),
}

/// A Zenoh subscription: read where it is, or handed on by a thread that wakes the loop.
pub enum ZenohReader<M: DeserializeOwned> {
    /// Taken from the subscriber's queue when the loop asks.
    Direct(ZenohSub<M>),
    /// Each sample handed on by [`Forwarder`]'s thread, which wakes the loop's wait.
    Forwarded(Forwarder<M>),
    /// Its forwarding thread could not start: nothing more comes (logged by the caller).
    Closed,
}

/// A Zenoh subscriber: ros2-client's, or fjr's with history for a latched topic.
pub enum ZenohSub<M> {
    /// ros2-client's (volatile topics).
    Plain(ros2_client::zenoh::Subscription<M>),
    /// fjr's, asking the publishers' caches (transient-local topics).
    Latched(LatchedSubscription<M>),
}

impl<M: DeserializeOwned> ZenohSub<M> {
    fn try_take(&self) -> ReadResult<Option<(M, MessageInfo)>> {
        match self {
            ZenohSub::Plain(s) => s.try_take(),
            ZenohSub::Latched(s) => s.try_take(),
        }
    }

    async fn async_take(&self) -> ReadResult<(M, MessageInfo)> {
        match self {
            ZenohSub::Plain(s) => s.async_take().await,
            ZenohSub::Latched(s) => s.async_take().await,
        }
    }
}

type Sample<M> = ReadResult<(M, MessageInfo)>;

/// The thread that takes a Zenoh subscription's samples as they arrive and hands them to the
/// loop's inbox, waking its wait. It ends, and the subscription with it, when this is dropped.
pub struct Forwarder<M> {
    inbox: Inbox<Sample<M>>,
    stop: Option<futures::channel::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl<M> Drop for Forwarder<M> {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl<M: DeserializeOwned + Send + 'static> Subscription<M> {
    /// The next pending sample without blocking; `Ok(None)` when there is none.
    pub fn take(&self) -> ReadResult<Option<(M, MessageInfo)>> {
        match self {
            Subscription::Dds(s) => s.take(),
            Subscription::Zenoh(ZenohReader::Direct(s)) => s.try_take(),
            Subscription::Zenoh(ZenohReader::Forwarded(f)) => f.inbox.take().transpose(),
            Subscription::Zenoh(ZenohReader::Closed) => Err(ReadError::Closed),
        }
    }

    /// The next sample, when it arrives. For a subscription no loop waits on ([`Subscription::register`]
    /// hands a Zenoh one's samples to the loop instead: taking them here is refused).
    pub async fn async_take(&self) -> ReadResult<(M, MessageInfo)> {
        match self {
            Subscription::Dds(s) => s.async_take().await,
            Subscription::Zenoh(ZenohReader::Direct(s)) => s.async_take().await,
            Subscription::Zenoh(ZenohReader::Forwarded(_)) => Err(ReadError::Internal {
                reason: "a subscription the loop waits on is taken by the loop".into(),
            }),
            Subscription::Zenoh(ZenohReader::Closed) => Err(ReadError::Closed),
        }
    }

    /// Wakes `wait` as `index` for each sample from now on. Over Zenoh this starts the forwarding
    /// thread (`fjr-zenoh-<index>`).
    pub fn register(&mut self, wait: &mut ReadyWait, index: usize) -> std::io::Result<()> {
        match self {
            Subscription::Dds(s) => wait.register(s, index),
            Subscription::Zenoh(z) => {
                if !matches!(z, ZenohReader::Direct(_)) {
                    return Ok(()); // already forwarded
                }
                // One waker per source. mio allows one per poll on some platforms; on Linux (epoll,
                // where fjr's nodes run) each is an eventfd of its own.
                let waker = wait.waker(index)?;
                let ZenohReader::Direct(sub) = std::mem::replace(z, ZenohReader::Closed) else {
                    return Ok(());
                };
                let (inbox, outbox) = intra::channel::<Sample<M>>(waker);
                let (stop_tx, stop_rx) = futures::channel::oneshot::channel::<()>();
                let thread = std::thread::Builder::new()
                    .name(format!("fjr-zenoh-{index}"))
                    .spawn(move || {
                        use futures::FutureExt;
                        let mut stop = stop_rx.fuse();
                        loop {
                            let next = futures::executor::block_on(async {
                                futures::select! {
                                    s = sub.async_take().fuse() => Some(s),
                                    _ = stop => None,
                                }
                            });
                            match next {
                                None | Some(Err(ReadError::Closed)) => break,
                                Some(s) => outbox.send(s),
                            }
                        }
                    })?;
                *z = ZenohReader::Forwarded(Forwarder {
                    inbox,
                    stop: Some(stop_tx),
                    thread: Some(thread),
                });
                Ok(())
            }
        }
    }

    /// Stops waking `wait` for this subscription's samples (they are still taken when asked).
    /// Over Zenoh the forwarding thread keeps handing them on.
    pub fn release(&mut self, wait: &ReadyWait) {
        if let Subscription::Dds(s) = self {
            wait.release(s);
        }
    }
}
