//! The shell both fjr nodes share: identity, parameters (declaration, resolution, services, live
//! updates), the `/diagnostics` publisher, repair of the node's publishers, one start and one
//! shutdown path.
//!
//! A node is then its endpoints, its pure logic and the translation between them:
//! ```text
//! NodeDecl ──resolve(args)──▶ ParamSet ──NodeShell::new──▶ shell (node, services, /diagnostics)
//!   shell.publisher / shell.subscription      endpoints, declared *before* the shell in the struct
//!   shell.start()                             parameter services served from here on
//!   loop { shell.param_changes(); …; shell.repair(&mut outputs); shell.publish_diagnostics(..) }
//!   shell.stop_services().await; drop(node)   services, then endpoints, then the DDS node
//! ```
//! Rust drops struct fields in declaration order, so a node that declares its endpoints before
//! its `NodeShell` field drops them before the DDS node, as ros2-client requires.

use crate::catalogue::{self, FjrMessage, Topic};
use crate::logging::NodeLog;
use crate::mw::{Context, Node, Subscription};
use crate::names::NodeIdentity;
use crate::node_params::{self, Check, LiveParams};
use crate::param_server::{self, ParamServer, ParamStore, ServingHandle};
use crate::port::{BasePort, Level, Wake};
use crate::realtime::Realtime;
use crate::resilient::{PublisherHealth, Repair, ResilientPublisher};
use crate::ros_args::RosArgs;
use crate::sentinel::{DdsEnded, Sentinel, Watched};
use crate::topics::TopicError;
use crate::wait::ReadyWait;
use anyhow::Context as _;
use fjr_core::params::{ParamError, ParamSet, ParamSpec};
use fjr_msgs::{DiagnosticArray, DiagnosticStatus, Header, Time};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// What a node declares about itself: its default name and its parameters.
#[derive(Clone, Copy)]
pub struct NodeDecl {
    /// Default node name (`-r __node:=…` renames it).
    pub name: &'static str,
    /// Its parameter declarations.
    pub params: &'static [ParamSpec],
    /// The other fjr node's declarations: a shared params file may set them, and they are then
    /// not "unknown" here.
    pub others: &'static [&'static [ParamSpec]],
    /// Rules across parameters (the typed configuration builds), run on the resolved set and on
    /// every runtime change.
    pub check: Check,
}

impl NodeDecl {
    /// The node's parameters from its command line (params files in order, then `-p`), checked.
    pub fn resolve(&self, args: &RosArgs, id: &NodeIdentity) -> Result<ParamSet, ParamError> {
        node_params::resolve_checked(args, id, self.params, self.others, self.check)
    }
}

/// A node's DDS node, parameter services and `/diagnostics` publisher.
pub struct NodeShell {
    serving: Option<ServingHandle>,
    param_server: Option<ParamServer>,
    /// Created by the first status, not with the node (see [`NodeShell::publish_diagnostics`]).
    diagnostics: Option<ResilientPublisher<DiagnosticArray>>,
    node: Node,
    id: NodeIdentity,
    log: NodeLog,
    live: LiveParams,
    changes: mpsc::Receiver<String>,
}

impl NodeShell {
    /// Creates the DDS node `id` on `ctx` with the parameter services of `decl` holding `params`
    /// (served from [`NodeShell::start`] on); the `/diagnostics` publisher comes with the first
    /// status.
    pub fn new(
        ctx: &Context,
        decl: &NodeDecl,
        id: NodeIdentity,
        params: ParamSet,
    ) -> anyhow::Result<Self> {
        let log = NodeLog::new(id.fully_qualified_name());
        let (store, live, changes) = ParamStore::new(params, decl.check, log.name());
        let mut node = ctx
            .new_node(id.node_name()?, param_server::node_options())
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("creating the node {}", log.name()))?;
        let param_server = Some(ParamServer::new(&mut node, store)?);
        Ok(Self {
            serving: None,
            param_server,
            diagnostics: None,
            node,
            id,
            log,
            live,
            changes,
        })
    }

    /// The node's name and namespace (for resolving topic names).
    pub fn id(&self) -> &NodeIdentity {
        &self.id
    }

    /// Log lines prefixed with the node's fully qualified name.
    pub fn log(&self) -> &NodeLog {
        &self.log
    }

    /// A publisher the node owns, on a catalogue topic as resolved for this node.
    pub fn publisher<M: FjrMessage>(
        &mut self,
        topic: &Topic<M>,
    ) -> Result<ResilientPublisher<M>, TopicError> {
        topic.resilient_publisher(&mut self.node, &self.id)
    }

    /// The same on another name (a topic whose name is a parameter).
    pub fn publisher_on<M: FjrMessage>(
        &mut self,
        topic: &Topic<M>,
        name: &str,
    ) -> Result<ResilientPublisher<M>, TopicError> {
        topic.resilient_publisher_on(&mut self.node, &self.id, name)
    }

    /// A subscription to a catalogue topic as resolved for this node.
    pub fn subscription<M: FjrMessage>(
        &mut self,
        topic: &Topic<M>,
    ) -> Result<Subscription<M>, TopicError> {
        topic.subscription(&mut self.node, &self.id)
    }

    /// The DDS node and the identity, to create endpoints the helpers above do not cover
    /// (`/clock`).
    pub fn endpoints(&mut self) -> (&mut Node, &NodeIdentity) {
        (&mut self.node, &self.id)
    }

    /// Starts serving the parameter services on the current tokio runtime (once).
    pub fn start(&mut self) {
        if let Some(server) = self.param_server.take() {
            self.serving = Some(server.spawn());
        }
    }

    /// The current parameter values.
    pub fn params(&self) -> ParamSet {
        self.live.snapshot()
    }

    /// The parameters after the runtime changes accepted since the last call (each logged as
    /// `parameter 'x' set to v`), or `None` when nothing changed. Never blocks.
    pub fn param_changes(&mut self) -> Option<ParamSet> {
        let mut changed = None;
        while let Ok(name) = self.changes.try_recv() {
            let p = changed.get_or_insert_with(|| self.live.snapshot());
            self.log
                .info(format_args!("parameter '{name}' set to {}", p.get(&name)));
        }
        changed
    }

    /// Replaces the writers a stall left blocked: the node's `publishers` and the shell's own.
    /// Cheap when none is stalled; call it once per loop period.
    pub fn repair(&mut self, publishers: &mut dyn Repair) {
        self.diagnostics.repair(&mut self.node);
        publishers.repair(&mut self.node);
    }

    /// Refused samples and replaced writers over the node's `publishers` and the shell's own.
    pub fn health(&self, publishers: &dyn Repair) -> PublisherHealth {
        publishers.health() + self.diagnostics.health()
    }

    /// Publishes one `/diagnostics` status, stamped with `sim_time` when the node runs on
    /// simulated time (as every topic it publishes), else with the wall clock.
    ///
    /// The first status creates the writer. Created with the node, it was sometimes never known to
    /// a Fast DDS participant that was there before the node: 3 of 73 such starts under load lost
    /// the node's statuses, against 0 of 143 with the writer created here (README, Known limits).
    /// The loop pays for creating it once, in the period of that first status.
    pub fn publish_diagnostics(&mut self, sim_time: Option<Time>, status: DiagnosticStatus) {
        if self.diagnostics.is_none() {
            match catalogue::DIAGNOSTICS.resilient_publisher(&mut self.node, &self.id) {
                Ok(p) => self.diagnostics = Some(p),
                Err(e) => {
                    // the next status tries again
                    log::error!("/diagnostics: creating the writer failed: {e}");
                    return;
                }
            }
        }
        let msg = DiagnosticArray {
            header: Header {
                stamp: sim_time.unwrap_or_else(Time::now),
                frame_id: String::new(),
            },
            status: vec![status],
        };
        if let Some(d) = self.diagnostics.as_mut() {
            d.publish(msg);
        }
    }

    /// Stops the parameter services and waits until their endpoints are gone. Then drop the node
    /// (its endpoints, then this shell): ros2-client and RustDDS log errors for any other order.
    pub async fn stop_services(&mut self) {
        if let Some(s) = self.serving.take() {
            s.stop().await;
        }
        self.param_server = None;
    }
}

/// The middleware half of both nodes' ports ([`BasePort`]), on DDS or Zenoh (the name is older):
/// the shell, the sentinel, the wait on the node's subscriptions and a deadline, the loop's clock,
/// the stop request, realtime scheduling. A node's port holds its endpoints, declared before this
/// field (they drop first), and registers the subscriptions its loop waits on
/// ([`DdsBase::register`]).
pub struct DdsBase {
    sentinel: Option<Sentinel>,
    wait: Result<ReadyWait, String>,
    started: Instant,
    stop: Option<watch::Receiver<bool>>,
    realtime: Realtime,
    shell: NodeShell,
}

impl DdsBase {
    /// The base of a node on `ctx`: its `shell`, a sentinel watching `watched` (the node's inputs,
    /// `what` in the warning when it cannot), its loop's scheduling `realtime`.
    pub fn new(
        ctx: &Context,
        shell: NodeShell,
        watched: Vec<Watched>,
        what: &str,
        realtime: Realtime,
    ) -> Self {
        let sentinel = Sentinel::spawn(ctx, watched, shell.log().clone())
            .map_err(|e| {
                shell.log().warn(format_args!(
                    "not watching the {what} for publishers of another type ({e})"
                ))
            })
            .ok();
        Self {
            sentinel,
            wait: ReadyWait::new().map_err(|e| e.to_string()),
            started: Instant::now(),
            stop: None,
            realtime,
            shell,
        }
    }

    /// The node's shell.
    pub fn shell(&self) -> &NodeShell {
        &self.shell
    }

    /// The node's shell, mutably (endpoints, repair).
    pub fn shell_mut(&mut self) -> &mut NodeShell {
        &mut self.shell
    }

    /// Wakes [`DdsBase::wait`] for `source`'s samples. If that fails the loop takes its inputs at
    /// its deadlines (logged once).
    pub fn register<M: serde::de::DeserializeOwned + Send + 'static>(
        &mut self,
        source: &mut Subscription<M>,
        index: usize,
    ) {
        if let Ok(w) = &mut self.wait {
            if let Err(e) = source.register(w, index) {
                self.wait = Err(e.to_string());
            }
        }
    }

    /// Stops waking [`DdsBase::wait`] for `source` (its samples are still taken when the loop
    /// asks). For a subscription whose samples come in process instead ([`crate::intra`]).
    pub fn release<M: serde::de::DeserializeOwned + Send + 'static>(
        &mut self,
        source: &mut Subscription<M>,
    ) {
        if let Ok(w) = &self.wait {
            source.release(w);
        }
    }

    /// An inbox whose samples wake [`DdsBase::wait`] as `index`, and its outbox for an in-process
    /// sender ([`crate::intra`]); None where this node cannot wait on samples (it then takes its
    /// inputs at its deadlines, and stays on DDS).
    pub fn inbox<T>(
        &mut self,
        index: usize,
    ) -> Option<(crate::intra::Inbox<T>, crate::intra::Outbox<T>)> {
        let waker = self.wait.as_ref().ok()?.waker(index).ok()?;
        Some(crate::intra::channel(waker))
    }

    /// Starts the node: parameter services served (on the current tokio runtime), the loop's
    /// clock at zero, `stop` watched.
    pub fn start(&mut self, stop: watch::Receiver<bool>) {
        self.shell.start();
        self.stop = Some(stop);
        self.started = Instant::now();
    }

    /// Stops the parameter services (see [`NodeShell::stop_services`]).
    pub async fn stop_services(&mut self) {
        self.shell.stop_services().await;
    }

    /// Waits for a registered subscription's sample or the deadline `until` (from the loop's
    /// start); never returns [`Wake::Due`] before it.
    pub fn wait(&mut self, until: Duration) -> Wake {
        let deadline = self.started + until;
        if let Ok(w) = &mut self.wait {
            match w.until_done(deadline, |_| true) {
                Ok(true) => return Wake::Ready,
                Ok(false) => {}
                Err(e) => self.wait = Err(e.to_string()),
            }
        }
        if let Err(e) = &mut self.wait {
            if !e.is_empty() {
                self.shell.log().warn(format_args!(
                    "cannot wait for samples and a deadline at once ({e}): inputs are taken at \
                     the deadlines from now"
                ));
                e.clear(); // said once
            }
        }
        if let Some(left) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(left);
        }
        Wake::Due
    }
}

/// Implements [`NodePort`](crate::port::NodePort) for a DDS port struct whose [`DdsBase`] is its
/// field `$base`, waiting on the subscriptions registered with it; further items (`repair`,
/// `health`) go in the braces.
#[macro_export]
macro_rules! dds_node_port {
    ($ty:ty, $base:ident { $($item:item)* }) => {
        impl $crate::port::NodePort for $ty {
            type Base = $crate::shell::DdsBase;
            fn base(&self) -> &Self::Base {
                &self.$base
            }
            fn base_mut(&mut self) -> &mut Self::Base {
                &mut self.$base
            }
            fn wait(&mut self, until: std::time::Duration) -> $crate::port::Wake {
                self.$base.wait(until)
            }
            $($item)*
        }
    };
}

/// Runs a node's loop `l` with `run` on a thread of its own named `name` (sleeping to a deadline
/// or waiting for a sample must not wait for the tokio runtime, which serves the parameter
/// services), then stops the parameter services of the loop's [`DdsBase`], which `base` finds.
pub async fn run_loop<L, R, E>(
    name: &str,
    l: L,
    run: impl FnOnce(&mut L) -> Result<R, E> + Send + 'static,
    base: fn(&mut L) -> &mut DdsBase,
) -> anyhow::Result<R>
where
    L: Send + 'static,
    R: Send + 'static,
    E: Into<anyhow::Error> + Send + 'static,
{
    let (r, mut l) = crate::wait::on_own_thread(name, l, run).await?;
    base(&mut l).stop_services().await;
    r.map_err(Into::into)
}

impl BasePort for DdsBase {
    fn now(&self) -> Duration {
        self.started.elapsed()
    }

    fn wall_stamp(&self) -> Time {
        Time::now()
    }

    fn arm(&mut self, until: Duration) {
        if let Ok(w) = &mut self.wait {
            if let Err(e) = w.arm(self.started + until) {
                self.wait = Err(e.to_string());
            }
        }
    }

    fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|s| *s.borrow())
    }

    fn alive(&self) -> Result<(), DdsEnded> {
        self.sentinel.as_ref().map_or(Ok(()), Sentinel::dds_alive)
    }

    fn param_changes(&mut self) -> Option<ParamSet> {
        self.shell.param_changes()
    }

    fn publish_diagnostics(&mut self, sim_time: Option<Time>, status: DiagnosticStatus) {
        self.shell.publish_diagnostics(sim_time, status)
    }

    fn other_type_publishers(&self) -> u64 {
        self.sentinel.as_ref().map_or(0, Sentinel::present)
    }

    fn log(&self, level: Level, msg: std::fmt::Arguments<'_>) {
        let log = self.shell.log();
        match level {
            Level::Info => log.info(msg),
            Level::Warn => log.warn(msg),
            Level::Error => log.error(msg),
        }
    }

    fn name(&self) -> &str {
        self.shell.log().name()
    }

    fn enter_loop(&mut self, what: &str) {
        reduce_timer_slack();
        if let Err(e) = self.realtime.enter_loop() {
            self.shell.log().warn(format_args!(
                "{}: {what} on normal scheduling ({e})",
                self.realtime.describe()
            ));
        }
    }
}

/// Linux lets a sleeping thread wake up to 50 µs late by default ("timer slack"), which at 1 kHz is
/// 5 % of the period on every tick; a loop thread asks for 1 ns. Best effort: failure leaves the
/// default, visible as lateness in /diagnostics.
fn reduce_timer_slack() {
    #[cfg(target_os = "linux")]
    // SAFETY: PR_SET_TIMERSLACK takes an integer argument and affects only the calling thread.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}
