//! [`NodeRecorder`]: one node process's part of a multi-process run's recording: the role's
//! recorder on the node's own stream (its part file, merged by the launcher at the end).

use planner::Path;
use rerun::RecordingStream;
use runtime::node::{Corrections, Estimate, SensorFrame, Steering};
use runtime::observer::Observer;
use runtime::scenario::Scenario;
use runtime::scoring::{MissionOutcome, TickScore};

use super::{
    ControllerRecorder, EstimatorRecorder, PlannerRecorder, Recorder, Role, SimRecorder, Target,
};

/// The recorder of one role.
// One per process, made once and never moved in a loop: its size does not matter.
#[allow(clippy::large_enum_variant)]
enum RoleRecorder {
    Sim(SimRecorder),
    Estimator(EstimatorRecorder),
    Planner(PlannerRecorder),
    Controller(ControllerRecorder),
}

/// One node's recorder on its own stream.
pub struct NodeRecorder {
    rec: super::Recording,
    role: RoleRecorder,
}

impl NodeRecorder {
    /// Opens the node's stream to `target` under the recording id `run_id`; the sim's
    /// stream is the primary one (it sends the recording's name and the blueprint).
    pub fn open(
        role: faults::Node,
        target: &Target,
        run_id: &str,
        scenario: &Scenario,
    ) -> anyhow::Result<Self> {
        let primary = if role == faults::Node::Sim {
            Role::Primary
        } else {
            Role::Part
        };
        let rec = super::open_part(target, run_id, primary)?;
        let stream = RecordingStream::clone(&rec);
        let role = match role {
            faults::Node::Sim => RoleRecorder::Sim(SimRecorder::new(stream, scenario)?),
            faults::Node::Estimator => {
                RoleRecorder::Estimator(EstimatorRecorder::new(stream, scenario)?)
            }
            faults::Node::Planner => RoleRecorder::Planner(PlannerRecorder::new(stream, scenario)?),
            faults::Node::Controller => {
                RoleRecorder::Controller(ControllerRecorder::new(stream, scenario)?)
            }
        };
        Ok(Self { rec, role })
    }

    /// Sends what is buffered, flushes and closes the file.
    pub fn close(self) -> anyhow::Result<()> {
        match self.role {
            RoleRecorder::Sim(r) => r.close()?,
            RoleRecorder::Estimator(r) => r.close()?,
            RoleRecorder::Planner(r) => r.close()?,
            RoleRecorder::Controller(r) => r.close()?,
        }
        super::close(self.rec)
    }
}

impl Observer for NodeRecorder {
    fn path(&mut self, path: &Path, version: u64, tick: u64, time_s: f64) -> anyhow::Result<()> {
        match &mut self.role {
            RoleRecorder::Planner(r) => r.path(path, version, tick, time_s),
            RoleRecorder::Controller(r) if version > 0 => r.replanned(version, tick, time_s),
            _ => Ok(()),
        }
    }

    fn estimate(
        &mut self,
        estimate: &Estimate,
        corrections: Corrections<'_>,
    ) -> anyhow::Result<()> {
        match &mut self.role {
            RoleRecorder::Estimator(r) => r.tick(estimate, corrections),
            _ => Ok(()),
        }
    }

    fn command(
        &mut self,
        tick: u64,
        time_s: f64,
        commanded: &Steering,
        braking: bool,
    ) -> anyhow::Result<()> {
        match &mut self.role {
            RoleRecorder::Controller(r) => r.tick(tick, time_s, commanded, braking),
            _ => Ok(()),
        }
    }

    fn sim_tick(
        &mut self,
        frame: &SensorFrame,
        estimate: &Estimate,
        applied: &Steering,
        score: &TickScore,
    ) -> anyhow::Result<()> {
        match &mut self.role {
            RoleRecorder::Sim(r) => r.tick(frame, estimate, applied, score),
            _ => Ok(()),
        }
    }

    fn finish(&mut self, outcome: &MissionOutcome) -> anyhow::Result<()> {
        match &mut self.role {
            RoleRecorder::Sim(r) => r.finish(outcome),
            _ => Ok(()),
        }
    }

    fn flush_now(&mut self) -> anyhow::Result<()> {
        match &mut self.role {
            RoleRecorder::Sim(r) => r.flush_now(),
            RoleRecorder::Estimator(r) => r.flush_now(),
            RoleRecorder::Planner(r) => r.flush_now(),
            RoleRecorder::Controller(r) => r.flush_now(),
        }
    }
}
