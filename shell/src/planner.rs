//! The planner's process loop: the mission path, latched, then one path per re-plan
//! request. It is off the per-tick path: it wakes for requests only (and, when a process
//! fault targets it, for the odometry that carries the sim's clock).

use bus::Topic;
use runtime::node::PlannerStep;
use runtime::observer::Observer;

use crate::convert;
use crate::report::NodeReport;
use crate::session::{Session, Waited, warn_first_rejection};
use crate::stamps::StampRules;

/// Serves `planner` until Stop: publishes the mission path (version 0, latched, kept
/// available to late subscribers), then answers each ReplanRequest with the Path of the
/// next version, stamped with the request's tick and time.
pub fn serve_planner(
    session: &mut Session,
    rules: StampRules,
    planner: &mut dyn PlannerStep,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    let bus = session.bus();
    let mut request_in = bus.subscriber::<bus::ReplanRequest>(Topic::ReplanRequest)?;
    // The sim's clock, for this node's process faults only.
    let mut clock_in = match session.has_process_faults() {
        true => Some(bus.subscriber::<bus::Odometry>(Topic::Odometry)?),
        false => None,
    };
    let mut path_out = bus.publisher::<bus::Path>(Topic::Path)?;
    let mission = planner.mission_path()?;
    observer.path(&mission, 0, 0, 0.0)?;
    path_out.send(convert::path_to_message(&mission, 0, 0, 0.0)?)?;
    let mut version = 0u64;
    let started = session.handshake(&mut [], &mut || Ok(path_out.update_connections()?))?;
    while started == Waited::Got(()) {
        let inputs: Vec<&dyn bus::Wakeable> = match &clock_in {
            Some(clock) => vec![&request_in, clock],
            None => vec![&request_in],
        };
        if let Waited::Stopped =
            session.wait_idle(&inputs, &mut || Ok(path_out.update_connections()?))?
        {
            break;
        }
        if let Some(clock) = &mut clock_in {
            while let Some(odometry) = clock.try_recv()? {
                session.advance(odometry.stamp.sim_time_s, observer);
            }
        }
        while let Some(message) = request_in.try_recv()? {
            if let Err(why) = rules.control_tick(&message.stamp) {
                request_in.reject_unexpected(&message, why);
                continue;
            }
            let request = convert::replan_from_message(&message);
            session.advance(request.time_s, observer);
            let path = planner.replan(&request)?;
            version += 1;
            tracing::info!(
                "planner: re-plan {version} at tick {} from ({:.2}, {:.2}) through waypoint {} on",
                request.tick,
                request.from.x,
                request.from.y,
                request.next_waypoint + 1
            );
            observer.path(&path, version, request.tick, request.time_s)?;
            path_out.send(convert::path_to_message(
                &path,
                version,
                request.tick,
                request.time_s,
            )?)?;
        }
    }
    warn_first_rejection(session.id(), "re-plan request", &mut request_in);
    let mut report = NodeReport::default()
        .with_control(session)
        .with_input(&request_in)
        .with_output(&path_out);
    if let Some(clock) = &clock_in {
        report = report.with_input(clock);
    }
    Ok(report)
}
