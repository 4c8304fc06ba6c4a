//! The controller node's logic: the path follower fed with [`Estimate`]s (through the bus
//! faults on the estimate topic), giving a [`Steering`] per control tick. It brakes when
//! its newest estimate is stale, and asks the planner for a new path when the estimate is
//! far off the current one ([`ControllerReply::Replan`]); the tick's command then waits
//! for that path ([`ControllerNode::replanned`]), in both run modes alike.

use controller::PathFollower;
use planner::Path;

use super::frame::{Estimate, Steering};
use super::planner::ReplanRequest;
use super::{ControllerReply, ControllerStep};
use crate::fault::BusLink;
use crate::scenario::Scenario;

/// After a re-plan, no new one for this long [s] (sim time): the robot needs time to
/// converge onto the new path.
const REPLAN_COOLDOWN_S: f64 = 2.0;

/// The controller node: a path follower at the mission speed, which asks for a new path
/// when the estimate is far off the current one.
pub struct ControllerNode {
    follower: PathFollower,
    estimate_link: BusLink<Estimate>,
    latest: Option<Estimate>,
    /// The tick that asked for a re-plan: (tick, time), waiting for the new path.
    waiting: Option<(u64, f64, ReplanRequest)>,
    config: controller::ControllerConfig,
    speed_mps: f64,
    /// Mission index of the current path's first waypoint.
    waypoint_offset: usize,
    /// The mission waypoints, and how many of them (in order) the estimate has come within
    /// `waypoint_radius_m` of: the referee's rule applied to the estimate, since the
    /// controller never sees the truth. A re-plan keeps every waypoint from there on.
    waypoints: Vec<geometry::Pose>,
    waypoint_radius_m: f64,
    waypoints_seen: usize,
    last_replan_s: Option<f64>,
    replans: u64,
    braking: bool,
    stale_ticks: u64,
    stale_stops: u64,
    last_target: geometry::Point,
    last_progress_m: f64,
    last_cross_track_m: f64,
    last_segment: u32,
}

impl ControllerNode {
    /// A follower of `path` with the scenario's law.
    pub fn new(scenario: &Scenario, path: Path) -> anyhow::Result<Self> {
        Ok(Self {
            follower: PathFollower::new(path, &scenario.controller)?,
            estimate_link: crate::fault::bus_link(scenario, faults::BusTopic::Estimate),
            latest: None,
            waiting: None,
            config: scenario.controller.clone(),
            speed_mps: scenario.mission.speed,
            waypoint_offset: 0,
            waypoints: scenario.mission.waypoint_poses(),
            waypoint_radius_m: scenario.mission.waypoint_radius,
            waypoints_seen: 0,
            last_replan_s: None,
            replans: 0,
            braking: false,
            stale_ticks: 0,
            stale_stops: 0,
            last_target: scenario.mission.start.to_pose().position(),
            last_progress_m: 0.0,
            last_cross_track_m: 0.0,
            last_segment: 0,
        })
    }

    /// What the bus faults did at this node's receiving end, by schedule index.
    pub fn fault_effects(&self) -> Vec<(usize, faults::FaultEffects)> {
        self.estimate_link.effects()
    }

    /// `Some` when this steering is too far off the path and a re-plan is due.
    pub fn replan_request(
        &self,
        estimate: &Estimate,
        steering: &Steering,
    ) -> Option<ReplanRequest> {
        let threshold = self.config.replan_distance_m;
        // NaN cross-track (an invalid estimate) never triggers a re-plan.
        let far_off = steering.cross_track_m.abs() > threshold;
        if threshold <= 0.0 || !far_off || steering.finished {
            return None;
        }
        if self
            .last_replan_s
            .is_some_and(|t| estimate.time_s - t < REPLAN_COOLDOWN_S)
        {
            return None;
        }
        // Progress along the path says which waypoints lie behind, but a waypoint counts
        // as passed only once the estimate came within its radius (the referee waits for
        // the truth there): a re-plan must not drop one that was gone round at a distance.
        let behind = self
            .follower
            .path()
            .waypoint_s_m
            .iter()
            .filter(|s| **s <= steering.progress_m)
            .count();
        Some(ReplanRequest {
            tick: estimate.tick,
            time_s: estimate.time_s,
            from: estimate.pose,
            next_waypoint: (self.waypoint_offset + behind).min(self.waypoints_seen),
        })
    }

    /// Follows `path` from now on; it starts at the estimate and reaches the mission
    /// waypoints from `request.next_waypoint` on.
    pub fn set_path(
        &mut self,
        path: Path,
        request: &ReplanRequest,
        time_s: f64,
    ) -> anyhow::Result<()> {
        self.follower = PathFollower::new(path, &self.config)?;
        self.waypoint_offset = request.next_waypoint;
        self.last_replan_s = Some(time_s);
        self.replans += 1;
        Ok(())
    }

    /// Re-plans so far.
    pub fn replans(&self) -> u64 {
        self.replans
    }

    /// The command at control tick `tick` (`time_s`) from the newest estimate the
    /// controller has (`None`: none yet). When that estimate is older than
    /// `controller.stale_estimate_s`, or there is none, it brakes: v = 0, ω = 0, until a
    /// fresh one arrives. Without bus faults the estimate is always this tick's, and this
    /// is [`Self::update`].
    pub fn command(&mut self, tick: u64, time_s: f64, latest: Option<&Estimate>) -> Steering {
        match latest {
            Some(estimate) if time_s - estimate.time_s <= self.config.stale_estimate_s => {
                self.braking = false;
                Steering {
                    tick,
                    ..self.update(estimate)
                }
            }
            _ => {
                if !self.braking {
                    self.braking = true;
                    self.stale_stops += 1;
                }
                self.stale_ticks += 1;
                let target = latest.map_or(self.last_target, |e| e.pose.position());
                Steering {
                    // Finite: the bus refuses NaN (the last guidance value, as shown).
                    cross_track_m: self.last_cross_track_m,
                    progress_m: self.last_progress_m,
                    segment_idx: self.last_segment,
                    ..Steering::standstill(tick, target)
                }
            }
        }
    }

    /// Control ticks spent braking for a stale estimate, and how many times it started.
    pub fn stale(&self) -> (u64, u64) {
        (self.stale_ticks, self.stale_stops)
    }

    /// The command for one estimate.
    pub fn update(&mut self, estimate: &Estimate) -> Steering {
        while let Some(waypoint) = self.waypoints.get(self.waypoints_seen)
            && estimate.pose.position().distance_to(waypoint.position()) <= self.waypoint_radius_m
        {
            self.waypoints_seen += 1;
        }
        let guidance = self.follower.update(estimate.pose, self.speed_mps);
        self.last_target = guidance.target;
        self.last_progress_m = guidance.progress_m;
        if guidance.cross_track_m.is_finite() {
            self.last_cross_track_m = guidance.cross_track_m;
        }
        self.last_segment = u32::try_from(guidance.segment_idx).unwrap_or(u32::MAX);
        Steering {
            tick: estimate.tick,
            v_mps: guidance.command.v_mps,
            omega_radps: guidance.command.omega_radps,
            target: guidance.target,
            cross_track_m: guidance.cross_track_m,
            progress_m: guidance.progress_m,
            segment_idx: u32::try_from(guidance.segment_idx).unwrap_or(u32::MAX),
            finished: guidance.finished,
        }
    }
}

impl ControllerStep for ControllerNode {
    fn step(&mut self, tick: u64, time_s: f64, estimate: Estimate) -> ControllerReply {
        if let Some(delivered) = self.estimate_link.pass(tick, time_s, estimate) {
            self.latest = Some(delivered);
        }
        let latest = self.latest;
        let steering = self.command(tick, time_s, latest.as_ref());
        if let Some(latest) = latest.filter(|_| !self.braking)
            && let Some(request) = self.replan_request(&latest, &steering)
        {
            self.waiting = Some((tick, time_s, request));
            return ControllerReply::Replan(request);
        }
        ControllerReply::Command(steering)
    }

    fn replanned(&mut self, path: Path) -> anyhow::Result<Steering> {
        let Some((tick, time_s, request)) = self.waiting.take() else {
            anyhow::bail!("a new path arrived but the controller asked for none");
        };
        self.set_path(path, &request, request.time_s)?;
        let latest = self.latest;
        Ok(self.command(tick, time_s, latest.as_ref()))
    }

    fn is_braking(&self) -> bool {
        self.braking
    }

    fn fault_effects(&self) -> Vec<(usize, faults::FaultEffects)> {
        ControllerNode::fault_effects(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::Pose;

    fn estimate_at(pose: Pose, time_s: f64) -> Estimate {
        Estimate {
            time_s,
            pose,
            ..Estimate::default()
        }
    }

    fn seed_controller() -> (ControllerNode, Scenario) {
        let scenario = Scenario::seed().expect("seed");
        let path = planner::MissionPlan::plan(&scenario.mission, &scenario.planner)
            .expect("plan")
            .path();
        (
            ControllerNode::new(&scenario, path).expect("controller"),
            scenario,
        )
    }

    #[test]
    fn far_off_the_path_asks_for_a_replan_then_waits_out_the_cooldown() {
        let (mut controller, _) = seed_controller();
        let near = estimate_at(Pose::new(0.0, 10.0, 0.0), 0.0);
        let steering = controller.update(&near);
        assert_eq!(controller.replan_request(&near, &steering), None);

        let far = estimate_at(Pose::new(0.0, 30.0, 0.0), 1.0);
        let steering = controller.update(&far);
        let request = controller
            .replan_request(&far, &steering)
            .expect("20 m off: re-plan");
        assert_eq!(request.from, far.pose);
        assert_eq!(request.next_waypoint, 0, "no waypoint passed yet");

        let mut planner =
            crate::node::PlannerNode::new(&Scenario::seed().expect("seed")).expect("planner");
        let path = crate::node::PlannerStep::replan(&mut planner, &request).expect("replan");
        assert_eq!(
            path.waypoint_s_m.len(),
            5,
            "through every remaining waypoint"
        );
        controller
            .set_path(path, &request, far.time_s)
            .expect("set path");
        let later = estimate_at(Pose::new(0.0, 60.0, 0.0), 2.0);
        let steering = controller.update(&later);
        assert_eq!(
            controller.replan_request(&later, &steering),
            None,
            "cooldown of 2 s"
        );
        assert_eq!(controller.replans(), 1);
    }

    /// Regression: a re-plan used to count a waypoint as passed once the estimate's progress
    /// along the path was beyond it, even when the robot went round it at a distance; the
    /// new path then skipped a waypoint the referee still waited for (NLGL's slip runs
    /// ended `path_ended`).
    #[test]
    fn a_replan_keeps_a_waypoint_the_estimate_went_round_at_a_distance() {
        let (mut controller, scenario) = seed_controller();
        let path = controller.follower.path().clone();
        let first_s = path.waypoint_s_m[0];
        // Along the path 1.5 m to its left: outside the 1 m waypoint radius, inside the
        // 10 m re-plan distance.
        let beside = |s: f64, offset_m: f64| {
            let on = path.pose_at(s).expect("on the path");
            let left = geometry::Point::new(-on.heading.sin(), on.heading.cos());
            Pose::new(
                on.x + offset_m * left.x,
                on.y + offset_m * left.y,
                on.heading,
            )
        };
        assert!(scenario.mission.waypoint_radius < 1.5);
        let mut t = 0.0;
        let mut s = 0.0;
        while s < first_s + 3.0 {
            let estimate = estimate_at(beside(s, 1.5), t);
            controller.update(&estimate);
            (s, t) = (s + 0.5, t + 0.1);
        }
        let far = estimate_at(beside(first_s + 3.0, 15.0), t + 3.0);
        let steering = controller.update(&far);
        assert!(
            steering.progress_m > first_s,
            "the premise: progress is past waypoint 1"
        );
        let request = controller
            .replan_request(&far, &steering)
            .expect("15 m off: re-plan");
        assert_eq!(
            request.next_waypoint, 0,
            "waypoint 1 was never within its radius"
        );
    }

    #[test]
    fn a_stale_estimate_brakes_and_a_fresh_one_resumes() {
        let (mut controller, scenario) = seed_controller();
        let stale_s = scenario.controller.stale_estimate_s;
        let start = scenario.mission.start.to_pose();
        let estimate = estimate_at(start, 1.0);
        let fresh = controller.command(50, 1.0, Some(&estimate));
        assert!(fresh.v_mps > 0.0, "{fresh:?}");
        assert!(!controller.is_braking());
        // Just inside the limit it still drives on the old estimate, stamped now.
        let aging = controller.command(60, 1.0 + stale_s, Some(&estimate));
        assert!(aging.v_mps > 0.0);
        assert_eq!(aging.tick, 60);
        // Past it: brake.
        let stale = controller.command(61, 1.0 + stale_s + 0.02, Some(&estimate));
        assert_eq!((stale.v_mps, stale.omega_radps), (0.0, 0.0));
        // Every field finite: the bus refuses a Command with NaN.
        assert!(stale.cross_track_m.is_finite() && stale.target.x.is_finite());
        assert!(every_field_finite(&stale));
        assert!(controller.is_braking());
        let none = controller.command(62, 2.0, None);
        assert_eq!(none.v_mps, 0.0);
        // A fresh estimate resumes.
        let back = estimate_at(start, 3.0);
        let resumed = controller.command(150, 3.0, Some(&back));
        assert!(resumed.v_mps > 0.0);
        assert!(!controller.is_braking());
        assert_eq!(controller.stale(), (2, 1));
    }

    /// What the bus asks of a Command (it refuses NaN and infinities).
    fn every_field_finite(steering: &Steering) -> bool {
        [
            steering.v_mps,
            steering.omega_radps,
            steering.target.x,
            steering.target.y,
            steering.cross_track_m,
            steering.progress_m,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    #[test]
    fn replan_distance_zero_never_replans() {
        let (_, mut scenario) = seed_controller();
        scenario.controller.replan_distance_m = 0.0;
        let path = planner::MissionPlan::plan(&scenario.mission, &scenario.planner)
            .expect("plan")
            .path();
        let mut controller = ControllerNode::new(&scenario, path).expect("controller");
        let far = estimate_at(Pose::new(0.0, 30.0, 0.0), 1.0);
        let steering = controller.update(&far);
        assert_eq!(controller.replan_request(&far, &steering), None);
    }
}
