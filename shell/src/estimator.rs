//! The estimator's process loop: odometry and scans in, one pose estimate out per tick.

use bus::Topic;
use runtime::node::EstimatorStep;
use runtime::observer::Observer;

use crate::convert;
use crate::report::NodeReport;
use crate::session::{Session, Waited};
use crate::stamps::StampRules;

/// Serves `estimator` over the bus until Stop: for each Odometry of tick k (and, when
/// `scan_follows`, the LidarScan of tick k, published just before it), one PoseEstimate
/// stamped with tick k. Inputs whose stamps break `rules` are rejected and counted.
pub fn serve_estimator(
    session: &mut Session,
    rules: StampRules,
    estimator: &mut dyn EstimatorStep,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    let bus = session.bus();
    let mut odometry_in = bus.subscriber::<bus::Odometry>(Topic::Odometry)?;
    let mut scan_in = bus.subscriber::<bus::LidarScan>(Topic::LidarScan)?;
    let mut estimate_out = bus.publisher::<bus::PoseEstimate>(Topic::PoseEstimate)?;
    if let Waited::Got(()) =
        session.handshake(&mut [&mut odometry_in, &mut scan_in], &mut || Ok(()))?
    {
        let mut last_tick = None;
        loop {
            let odometry = match session.wait_for(&mut odometry_in, "odometry", "sim", |o| {
                rules.after(&o.stamp, last_tick).map(|()| true)
            })? {
                Waited::Got(odometry) => odometry,
                Waited::Stopped => break,
            };
            last_tick = Some(odometry.stamp.tick);
            let (tick, time_s) = (odometry.stamp.tick, odometry.stamp.sim_time_s);
            session.advance(time_s, observer);
            let scan = if odometry.scan_follows != 0 {
                match session.wait_for(&mut scan_in, "lidar scan", "sim", |s| {
                    rules.exactly(&s.stamp, tick).map(|()| true)
                })? {
                    Waited::Got(scan) => Some(convert::observations_from_message(&scan)),
                    Waited::Stopped => break,
                }
            } else {
                None
            };
            let estimate = estimator.step(
                tick,
                time_s,
                convert::odometry_from_message(&odometry),
                scan,
            )?;
            estimate_out.send(convert::estimate_to_message(&estimate))?;
            observer.estimate(&estimate, estimator.corrections())?;
        }
    }
    Ok(NodeReport {
        fault_effects: estimator.fault_effects(),
        ..NodeReport::default()
    }
    .with_control(session)
    .with_input(&odometry_in)
    .with_input(&scan_in)
    .with_output(&estimate_out))
}
