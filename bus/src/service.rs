//! Opening a topic's two iceoryx2 services, the publish-subscribe one with the topic's
//! [`Topic::qos`] and the event one paired with it, under the topic's service name.

use iceoryx2::prelude::{Node, ServiceName, ipc};
use iceoryx2::service::builder::publish_subscribe;
use iceoryx2::service::port_factory::{event, publish_subscribe as publish_subscribe_factory};

use crate::error::BusError;
use crate::messages::Message;
use crate::topic::Topic;

/// The publish-subscribe service `builder` of `topic` with the topic's [`Topic::qos`]: the
/// one place the settings are applied, since opening a service with other settings than it
/// was created with fails.
pub(crate) fn with_qos<T: Message>(
    builder: publish_subscribe::Builder<T, (), ipc::Service>,
    topic: Topic,
) -> publish_subscribe::Builder<T, (), ipc::Service> {
    let q = topic.qos();
    builder
        .history_size(q.history_size)
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .enable_safe_overflow(q.enable_safe_overflow)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
}

/// Opens (or creates) the publish-subscribe service of `topic` with payload `T`.
pub(crate) fn open_publish_subscribe<T: Message>(
    node: &Node<ipc::Service>,
    topic: Topic,
) -> Result<publish_subscribe_factory::PortFactory<ipc::Service, T, ()>, BusError> {
    with_qos(
        node.service_builder(&service_name(topic)?)
            .publish_subscribe::<T>(),
        topic,
    )
    .open_or_create()
    .map_err(|e| {
        BusError::iceoryx(
            format!(
                "opening service {:?} for payload {}",
                topic.service_name(),
                core::any::type_name::<T>()
            ),
            e,
        )
    })
}

/// Opens (or creates) the event service paired with `topic`: one notifier per publisher,
/// one listener per subscriber of its [`Topic::qos`].
pub(crate) fn open_event(
    node: &Node<ipc::Service>,
    topic: Topic,
) -> Result<event::PortFactory<ipc::Service>, BusError> {
    let q = topic.qos();
    node.service_builder(&service_name(topic)?)
        .event()
        .max_notifiers(q.max_publishers)
        .max_listeners(q.max_subscribers)
        .open_or_create()
        .map_err(|e| {
            BusError::iceoryx(
                format!("opening event service {:?}", topic.service_name()),
                e,
            )
        })
}

pub(crate) fn service_name(topic: Topic) -> Result<ServiceName, BusError> {
    ServiceName::new(topic.service_name())
        .map_err(|e| BusError::iceoryx(format!("service name {:?}", topic.service_name()), e))
}
