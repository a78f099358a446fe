//! `/clock` as ROS 2 tools use it: `rosgraph_msgs/msg/Clock`.
//!
//! ros2-client's own sim time listens for `builtin_interfaces/Time` on `/clock`, a type no ROS
//! tool publishes, so it follows neither Gazebo nor `ros2 bag play --clock`, and each spinner
//! adds that wrongly-typed `/clock` reader to the graph. These two helpers publish and follow
//! the real type; a node that follows simulated time takes its time from [`ClockFollower`]
//! instead of `Node::time_now()`.

use crate::mw::{Node, Subscription};
use fjr_msgs::{Clock, Time};

use crate::{
    catalogue,
    names::NodeIdentity,
    resilient::{PublisherHealth, Repair, ResilientPublisher},
    topics::TopicError,
};

/// Publishes simulated time on `/clock`, through a [`ResilientPublisher`] (a suspended reader
/// must not stop the clock).
pub struct ClockPublisher {
    publisher: ResilientPublisher<Clock>,
}

impl ClockPublisher {
    /// A `/clock` publisher (after `id`'s remapping) with the catalogue's offered QoS ([`crate::context::clock_publisher_qos`]).
    pub fn new(node: &mut Node, id: &NodeIdentity) -> Result<Self, TopicError> {
        Ok(ClockPublisher {
            publisher: catalogue::CLOCK.resilient_publisher(node, id)?,
        })
    }

    /// Publishes `t` without blocking; false when the sample was refused.
    pub fn publish(&mut self, t: Time) -> bool {
        self.publisher.publish(Clock { clock: t })
    }
}

impl Repair for ClockPublisher {
    fn repair(&mut self, node: &mut Node) {
        self.publisher.repair(node)
    }

    fn health(&self) -> PublisherHealth {
        self.publisher.health()
    }
}

/// Follows `/clock`: keeps the newest time received.
pub struct ClockFollower {
    subscription: Subscription<Clock>,
    latest: Option<Time>,
}

impl ClockFollower {
    /// A `/clock` subscription (after `id`'s remapping) with [`crate::context::clock_qos`] (best-effort depth 1,
    /// like rclcpp/rclpy, so it hears both best-effort and reliable clock sources).
    pub fn new(node: &mut Node, id: &NodeIdentity) -> Result<Self, TopicError> {
        Ok(ClockFollower {
            subscription: catalogue::CLOCK.subscription(node, id)?,
            latest: None,
        })
    }

    /// Takes every pending sample without blocking and returns the newest time seen so far
    /// (`None` until the first sample). Read errors are skipped: a corrupt sample must not
    /// stop time.
    pub fn poll(&mut self) -> Option<Time> {
        loop {
            match self.subscription.take() {
                Ok(Some((c, _))) => self.latest = Some(c.clock),
                Ok(None) => break,
                Err(e) => {
                    log::warn!("/clock read error: {e:?}");
                    break;
                }
            }
        }
        self.latest
    }

    /// Takes the next pending `/clock` sample without blocking and returns its time (it becomes
    /// [`ClockFollower::latest`]); None when there is none. Read errors are skipped, as in
    /// [`ClockFollower::poll`].
    pub fn take_next(&mut self) -> Option<Time> {
        match self.subscription.take() {
            Ok(Some((c, _))) => {
                self.latest = Some(c.clock);
                Some(c.clock)
            }
            Ok(None) => None,
            Err(e) => {
                log::warn!("/clock read error: {e:?}");
                None
            }
        }
    }

    /// The subscription, to wait on it ([`crate::shell::DdsBase::register`]).
    pub fn subscription_mut(&mut self) -> &mut Subscription<Clock> {
        &mut self.subscription
    }

    /// The newest time seen, without taking new samples.
    pub fn latest(&self) -> Option<Time> {
        self.latest
    }
}
