//! The start of a run: every node must say Ready within the startup timeout, then the
//! launcher says Start. When time runs out, only the nodes at fault are named: a node
//! waits for its inputs' publishers before it says Ready, so a missing controller keeps
//! the sim from saying Ready too. The launcher tells the two apart by the run's services
//! it created: a node that never opened its output topics never joined; one that did and
//! still said no Ready is stuck in its own start.

use std::time::{Duration, Instant};

use bus::{ControlKind, RunServices, Topic};
use shell::protocol::{StopReason, role_of};

use super::supervisor::Supervisor;
use super::watch::{Failure, Watch};

/// Waits until every node said Ready (within `timeout` of the launch), then says Start.
pub(super) fn start(
    watch: &mut Watch,
    supervisor: &mut Supervisor,
    services: &RunServices,
    timeout: Duration,
) -> Result<(), Failure> {
    let deadline = Instant::now() + timeout;
    let roles: Vec<faults::Node> = watch.plans.iter().map(|p| p.role).collect();
    let mut ready: Vec<faults::Node> = Vec::new();
    while ready.len() < roles.len() {
        for message in watch.poll(supervisor, StopReason::StartupFailed, " during startup")? {
            if message.control_kind() == Ok(ControlKind::Ready)
                && let Some(role) = message.node_id().ok().and_then(role_of)
                && !ready.contains(&role)
            {
                ready.push(role);
            }
        }
        if Instant::now() > deadline {
            let waiting: Vec<faults::Node> = roles
                .iter()
                .copied()
                .filter(|r| !ready.contains(r))
                .collect();
            return Err(blame(watch, services, &waiting, timeout));
        }
        watch.beat_if_due();
        let _ = bus::wait_any(&[&watch.control_in], Duration::from_millis(5));
    }
    watch.say(ControlKind::Start, 0, 0);
    // Heartbeats count from Start.
    for (_, heard) in &mut watch.last_heard {
        *heard = Instant::now();
    }
    Ok(())
}

/// The failure of a startup that timed out with `waiting` not Ready: the nodes that never
/// joined if there are any, else the ones that joined and said nothing.
fn blame(
    watch: &Watch,
    services: &RunServices,
    waiting: &[faults::Node],
    timeout: Duration,
) -> Failure {
    let absent: Vec<(faults::Node, Topic)> = waiting
        .iter()
        .filter_map(|role| {
            outputs(*role)
                .find(|topic| services.publisher_count(*topic) == 0)
                .map(|topic| (*role, topic))
        })
        .collect();
    let mut limit = format!("within {timeout:?} (the startup timeout, --startup-timeout)");
    if let Some(dropped) = &watch.first_dropped {
        limit.push_str(&format!(
            "; the launcher dropped invalid control messages meanwhile, the first: {dropped}"
        ));
    }
    if let Some((first, _)) = absent.first() {
        let topics: Vec<String> = absent
            .iter()
            .map(|(role, topic)| {
                format!(
                    "{} (no publisher on `{}`)",
                    watch.label(*role),
                    topic.service_name()
                )
            })
            .collect();
        let mut failure = watch.failure(
            StopReason::StartupFailed,
            Some(*first),
            format!(
                "never joined run {} {limit}: is it running, with run id {}? Missing: {}",
                watch.run_id,
                watch.run_id,
                topics.join(", ")
            ),
        );
        if absent.len() > 1 {
            failure.node = absent
                .iter()
                .map(|(role, _)| watch.label(*role))
                .collect::<Vec<_>>()
                .join(", ");
        }
        return failure;
    }
    let mut failure = watch.failure(
        StopReason::StartupFailed,
        waiting.first().copied(),
        format!("joined but sent no Ready {limit}"),
    );
    failure.node = waiting
        .iter()
        .map(|role| watch.label(*role))
        .collect::<Vec<_>>()
        .join(", ");
    failure
}

/// The data topics `role` publishes (every node also publishes run control).
fn outputs(role: faults::Node) -> impl Iterator<Item = Topic> {
    Topic::ALL
        .into_iter()
        .filter(move |t| *t != Topic::RunControl && t.publishers().contains(&role.name()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_role_publishes_a_data_topic() {
        for role in super::super::nodes::NODES {
            assert!(outputs(role).next().is_some(), "{}", role.name());
        }
        assert_eq!(
            outputs(faults::Node::Controller).collect::<Vec<_>>(),
            [Topic::Command, Topic::ReplanRequest]
        );
    }
}
