//! [`RunServices`]: every service of a run, created by its launcher with the run's limits
//! before any node starts ([`Bus::create_run_services`]), so that the limits are the
//! creator's and no process beyond the run's own nodes can open a publisher; and
//! [`Bus::run_services_exist`], which a node joining by hand waits for.

use iceoryx2::prelude::{PortFactory, ipc};
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::error::BusError;
use crate::messages::{
    Command, LidarScan, Message, MissionStatus, Odometry, Path, PoseEstimate, ReplanRequest,
    RunControl,
};
use crate::service::{service_name, with_qos};
use crate::topic::Topic;
use crate::transport::Bus;

impl Bus {
    /// Creates every service of the run with its [`Topic::qos`] (the launcher does this
    /// before it starts a node): the run's limits are then the creator's, whatever a
    /// process that opens them later asks for, so that no process beyond the run's own
    /// nodes can open a publisher. Fails with [`BusError::ServiceExists`] when a service
    /// exists already (another process uses the run id, or a dead run left it behind).
    /// The services live as long as the returned [`RunServices`]; run control comes
    /// last, so a node that finds it finds every other one.
    pub fn create_run_services(&self) -> Result<RunServices, BusError> {
        let node = self.node();
        let mut held: Vec<Box<dyn HeldService>> = Vec::with_capacity(Topic::ALL.len());
        for topic in Topic::ALL {
            held.push(match topic {
                Topic::Odometry => Box::new(create_both::<Odometry>(node, topic)?),
                Topic::LidarScan => Box::new(create_both::<LidarScan>(node, topic)?),
                Topic::PoseEstimate => Box::new(create_both::<PoseEstimate>(node, topic)?),
                Topic::Path => Box::new(create_both::<Path>(node, topic)?),
                Topic::Command => Box::new(create_both::<Command>(node, topic)?),
                Topic::ReplanRequest => Box::new(create_both::<ReplanRequest>(node, topic)?),
                Topic::MissionStatus => Box::new(create_both::<MissionStatus>(node, topic)?),
                Topic::RunControl => Box::new(create_both::<RunControl>(node, topic)?),
            });
        }
        Ok(RunServices { held })
    }

    /// True once the run's services exist (its launcher created them): run control, the
    /// last it creates, can be opened.
    pub fn run_services_exist(&self) -> bool {
        let q = Topic::RunControl.qos();
        service_name(Topic::RunControl).is_ok_and(|name| {
            self.node()
                .service_builder(&name)
                .publish_subscribe::<RunControl>()
                .history_size(q.history_size)
                .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
                .max_publishers(q.max_publishers)
                .max_subscribers(q.max_subscribers)
                .open()
                .is_ok()
        })
    }
}

/// Every service of a run, created by [`Bus::create_run_services`] and kept alive while
/// this value lives.
pub struct RunServices {
    held: Vec<Box<dyn HeldService>>,
}

impl RunServices {
    /// Publishers on `topic` now, in any process of the run.
    pub fn publisher_count(&self, topic: Topic) -> usize {
        self.held
            .iter()
            .find(|h| h.topic() == topic)
            .map_or(0, |h| h.publishers())
    }
}

impl std::fmt::Debug for RunServices {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RunServices({} topics)", self.held.len())
    }
}

/// Creates the publish-subscribe service of `topic` with payload `T` and its event
/// service, both with the topic's QoS; `Err(BusError::ServiceExists)` when either exists
/// already (another process uses the run id, or a dead run left it).
fn create_both<T: Message>(
    node: &iceoryx2::prelude::Node<ipc::Service>,
    topic: Topic,
) -> Result<Claimed<T>, BusError> {
    let q = topic.qos();
    let exists = |what: &str, detail: String| BusError::ServiceExists {
        topic: topic.service_name(),
        detail: format!("{what}: {detail}"),
    };
    let data = with_qos(
        node.service_builder(&service_name(topic)?)
            .publish_subscribe::<T>(),
        topic,
    )
    .create()
    .map_err(|e| exists("publish-subscribe", format!("{e:?}")))?;
    let events = node
        .service_builder(&service_name(topic)?)
        .event()
        .max_notifiers(q.max_publishers)
        .max_listeners(q.max_subscribers)
        .create()
        .map_err(|e| exists("event", format!("{e:?}")))?;
    Ok(Claimed {
        topic,
        data,
        _events: events,
    })
}

/// A topic's two services, held open by the launcher for the whole run.
struct Claimed<T: Message> {
    topic: Topic,
    data: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    _events: event::PortFactory<ipc::Service>,
}

/// What the launcher asks of a service it holds, whatever its payload.
trait HeldService {
    /// The topic.
    fn topic(&self) -> Topic;
    /// Publishers on it now.
    fn publishers(&self) -> usize;
}

impl<T: Message> HeldService for Claimed<T> {
    fn topic(&self) -> Topic {
        self.topic
    }
    fn publishers(&self) -> usize {
        self.data.dynamic_config().number_of_publishers()
    }
}
