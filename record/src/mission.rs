//! [`MissionRecorder`]: all four roles on one stream, the in-process run's recorder. The
//! recording work runs on a [`Worker`] thread; the mission loop only hands over copies of
//! each tick's data, one job per tick.

use estimator::{CorrectionOutcome, LandmarkObservation};
use planner::Path;
use rerun::RecordingStream;
use runtime::node::{Corrections, Estimate, SensorFrame, Steering};
use runtime::observer::Observer;
use runtime::scenario::Scenario;
use runtime::scoring::{MissionOutcome, TickScore};

use super::{
    ControllerRecorder, EstimatorRecorder, PlannerRecorder, Recorder, Role, SimRecorder, Target,
    Worker,
};

/// The four role recorders of one stream.
struct Roles {
    sim: SimRecorder,
    estimator: EstimatorRecorder,
    controller: ControllerRecorder,
    planner: PlannerRecorder,
}

/// What the estimator's corrections did in the tick being collected, owned: each
/// observation of the scan, the odometry-scale state.
type Said = (
    Option<Vec<(LandmarkObservation, CorrectionOutcome)>>,
    Option<(f64, f64)>,
);

/// All four roles on one stream, recording on a thread of its own.
pub struct MissionRecorder {
    rec: super::Recording,
    roles: Worker<Roles>,
    /// The tick's estimate and command, handed over with the sim's part of the tick.
    estimate: Option<(Estimate, Said)>,
    command: Option<(u64, f64, Steering, bool)>,
}

impl MissionRecorder {
    /// Opens the stream and logs the static world.
    pub fn open(scenario: &Scenario, target: &Target, recording_id: &str) -> anyhow::Result<Self> {
        let rec = super::open(target, recording_id, Role::Primary)?;
        let roles = Roles {
            sim: SimRecorder::new(RecordingStream::clone(&rec), scenario)?,
            estimator: EstimatorRecorder::new(RecordingStream::clone(&rec), scenario)?,
            controller: ControllerRecorder::new(RecordingStream::clone(&rec), scenario)?,
            planner: PlannerRecorder::new(RecordingStream::clone(&rec), scenario)?,
        };
        Ok(Self {
            roles: Worker::spawn("recorder", roles)?,
            rec,
            estimate: None,
            command: None,
        })
    }

    /// Waits for the recorder thread, flushes and closes the file.
    pub fn close(self) -> anyhow::Result<()> {
        let Roles {
            sim,
            estimator,
            controller,
            planner,
        } = self.roles.finish()?;
        sim.close()?;
        estimator.close()?;
        controller.close()?;
        planner.close()?;
        super::close(self.rec)
    }
}

impl Observer for MissionRecorder {
    fn path(&mut self, path: &Path, version: u64, tick: u64, time_s: f64) -> anyhow::Result<()> {
        let path = path.clone();
        self.roles.submit(move |roles| {
            roles.planner.path(&path, version, tick, time_s)?;
            if version > 0 {
                roles.controller.replanned(version, tick, time_s)?;
            }
            Ok(())
        })
    }

    fn estimate(
        &mut self,
        estimate: &Estimate,
        corrections: Corrections<'_>,
    ) -> anyhow::Result<()> {
        let said = (
            corrections.scan.map(<[_]>::to_vec),
            corrections.odometry_scale,
        );
        self.estimate = Some((*estimate, said));
        Ok(())
    }

    fn command(
        &mut self,
        tick: u64,
        time_s: f64,
        commanded: &Steering,
        braking: bool,
    ) -> anyhow::Result<()> {
        self.command = Some((tick, time_s, *commanded, braking));
        Ok(())
    }

    fn sim_tick(
        &mut self,
        frame: &SensorFrame,
        estimate: &Estimate,
        applied: &Steering,
        score: &TickScore,
    ) -> anyhow::Result<()> {
        let (frame, estimate, applied, score) = (frame.clone(), *estimate, *applied, *score);
        let said = self.estimate.take();
        let command = self.command.take();
        self.roles.submit(move |roles| {
            roles.sim.tick(&frame, &estimate, &applied, &score)?;
            if let Some((estimate, (scan, odometry_scale))) = said {
                let corrections = Corrections {
                    scan: scan.as_deref(),
                    odometry_scale,
                };
                roles.estimator.tick(&estimate, corrections)?;
            }
            match command {
                Some((tick, time_s, commanded, braking)) => {
                    roles.controller.tick(tick, time_s, &commanded, braking)
                }
                None => Ok(()),
            }
        })
    }

    fn finish(&mut self, outcome: &MissionOutcome) -> anyhow::Result<()> {
        let outcome = outcome.clone();
        self.roles.submit(move |roles| roles.sim.finish(&outcome))
    }
}
