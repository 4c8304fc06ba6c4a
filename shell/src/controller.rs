//! The controller's process loop: pose estimates in, one command out per tick; re-plans
//! through the planner when the controller asks for one.

use bus::Topic;
use planner::Path;
use runtime::node::{ControllerReply, ControllerStep};
use runtime::observer::Observer;

use crate::convert;
use crate::report::NodeReport;
use crate::session::{Session, Waited};
use crate::stamps::StampRules;

/// Serves the controller that `make` builds from the mission path, until Stop: for each
/// PoseEstimate of tick k one Command stamped with tick k. When the controller asks for a
/// new path, the command of that tick waits for it: a ReplanRequest goes to the planner,
/// and the Path with the next version comes back first (lockstep, so both run modes
/// re-plan alike).
pub fn serve_controller<C: ControllerStep>(
    session: &mut Session,
    rules: StampRules,
    make: impl FnOnce(Path) -> anyhow::Result<C>,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    let bus = session.bus();
    let mut path_in = bus.subscriber::<bus::Path>(Topic::Path)?;
    let mut estimate_in = bus.subscriber::<bus::PoseEstimate>(Topic::PoseEstimate)?;
    let mut command_out = bus.publisher::<bus::Command>(Topic::Command)?;
    let mut replan_out = bus.publisher::<bus::ReplanRequest>(Topic::ReplanRequest)?;
    // The controller, once it has been built from the mission path (a Stop can come first).
    let controller = 'serve: {
        if let Waited::Stopped =
            session.handshake(&mut [&mut path_in, &mut estimate_in], &mut || Ok(()))?
        {
            break 'serve None;
        }
        // The mission path is latched: it may come before or after Start.
        let mission = match session.wait_for(&mut path_in, "mission path", "planner", |p| {
            Ok(p.version == 0)
        })? {
            Waited::Got(path) => convert::path_from_message(&path),
            Waited::Stopped => break 'serve None,
        };
        let mut controller = make(mission)?;
        let mut version = 0u64;
        let mut last_tick = None;
        loop {
            let message =
                match session.wait_for(&mut estimate_in, "pose estimate", "estimator", |e| {
                    rules.after(&e.stamp, last_tick).map(|()| true)
                })? {
                    Waited::Got(estimate) => estimate,
                    Waited::Stopped => break,
                };
            last_tick = Some(message.stamp.tick);
            let (tick, time_s) = (message.stamp.tick, message.stamp.sim_time_s);
            session.advance(time_s, observer);
            let estimate = convert::estimate_from_message(&message);
            let steering = match controller.step(tick, time_s, estimate) {
                ControllerReply::Command(steering) => steering,
                ControllerReply::Replan(request) => {
                    replan_out.send(convert::replan_to_message(&request))?;
                    let wanted = version + 1;
                    let path =
                        match session.wait_for(&mut path_in, "re-planned path", "planner", |p| {
                            if p.version == wanted {
                                rules.exactly(&p.stamp, tick).map(|()| true)
                            } else {
                                Ok(false)
                            }
                        })? {
                            Waited::Got(path) => convert::path_from_message(&path),
                            Waited::Stopped => break,
                        };
                    version = wanted;
                    observer.path(&path, version, request.tick, request.time_s)?;
                    controller.replanned(path)?
                }
            };
            command_out.send(convert::steering_to_message(&steering, time_s))?;
            observer.command(tick, time_s, &steering, controller.is_braking())?;
        }
        Some(controller)
    };
    Ok(NodeReport {
        fault_effects: controller
            .as_ref()
            .map(ControllerStep::fault_effects)
            .unwrap_or_default(),
        ..NodeReport::default()
    }
    .with_control(session)
    .with_input(&path_in)
    .with_input(&estimate_in)
    .with_output(&command_out)
    .with_output(&replan_out))
}
