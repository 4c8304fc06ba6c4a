//! Helpers shared by the bus integration tests: unique run ids that clean up after
//! themselves, sample messages with non-trivial values, and thread CPU time.
#![allow(dead_code)]

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use bus::*;

/// A run id unique to this test process and call, whose resources are removed on drop
/// (also when the test fails).
pub struct TestRun {
    pub id: String,
}

impl TestRun {
    pub fn new(tag: &str) -> Self {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let id = format!("t{}-{tag}-{n}", std::process::id());
        assert!(id.len() <= MAX_RUN_ID_LEN, "test run id too long: {id}");
        let _ = remove_run_resources(&id);
        TestRun { id }
    }
}

impl Drop for TestRun {
    fn drop(&mut self) {
        let _ = remove_run_resources(&self.id);
    }
}

pub const SHORT: Duration = Duration::from_millis(500);

/// Nanoseconds this thread has spent on a CPU (schedstat; falls back to the 10 ms
/// resolution utime + stime of /proc/thread-self/stat).
pub fn thread_cpu_ns() -> u64 {
    if let Ok(s) = std::fs::read_to_string("/proc/thread-self/schedstat")
        && let Some(Ok(ns)) = s.split_whitespace().next().map(str::parse::<u64>)
    {
        return ns;
    }
    let stat = std::fs::read_to_string("/proc/thread-self/stat").expect("thread stat");
    // Fields after the parenthesised command: state is field 3, utime 14, stime 15.
    let rest = &stat[stat.rfind(')').expect("comm") + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap();
    ticks * 10_000_000
}

pub fn stamp(tick: u64) -> Stamp {
    Stamp::new(tick, tick as f64 * 0.005 + 1e-13)
}

pub fn odometry(tick: u64) -> Odometry {
    Odometry {
        stamp: stamp(tick),
        v_mps: 1.0 / 3.0 + tick as f64,
        omega_radps: -0.1 * std::f64::consts::PI,
        scan_follows: 1,
        _pad: 0,
    }
}

pub fn lidar_scan(tick: u64) -> LidarScan {
    let mut s = LidarScan::zeroed();
    s.stamp = stamp(tick);
    s.n_observations = MAX_OBSERVATIONS as u32;
    for (i, o) in s.observations.iter_mut().enumerate() {
        o.landmark_id = 100 + i as u32;
        o.range_m = 0.1 + i as f64 / 7.0;
        o.bearing_rad = (i as f64).sin();
    }
    s
}

pub fn pose_estimate(tick: u64) -> PoseEstimate {
    let mut p = PoseEstimate::zeroed();
    p.stamp = stamp(tick);
    p.x_m = 1e-300;
    p.y_m = -12345.678901234567;
    p.heading_rad = std::f64::consts::PI - 1e-15;
    for (i, c) in p.covariance.iter_mut().enumerate() {
        *c = (i as f64 + 1.0).sqrt() * 1e-3;
    }
    p.updates = 17;
    p.gated = 3;
    p.rejected_invalid = 1;
    p.nis_sum = 42.5;
    p.nis_count = 17;
    p
}

pub fn path(tick: u64, version: u64) -> Path {
    let mut p = Path::zeroed();
    p.stamp = stamp(tick);
    p.version = version;
    p.n_segments = MAX_SEGMENTS as u32;
    p.n_waypoints = 3;
    for (i, s) in p.segments.iter_mut().enumerate() {
        s.kind = (i % 2) as u32;
        s.a = [i as f64, 0.5, -1.0 / (i as f64 + 1.0), 2.0, 0.25, 0.0];
    }
    p.waypoint_s_m[..3].copy_from_slice(&[0.0, 10.5, 21.25]);
    p
}

pub fn command(tick: u64) -> Command {
    Command {
        stamp: stamp(tick),
        v_mps: 0.7,
        omega_radps: -0.123456789,
        target_x_m: 4.0,
        target_y_m: -2.5,
        cross_track_m: 0.01,
        progress_m: 33.3,
        segment_idx: 5,
        finished: 0,
    }
}

pub fn replan_request(tick: u64) -> ReplanRequest {
    ReplanRequest {
        stamp: stamp(tick),
        x_m: 1.5,
        y_m: -2.5,
        heading_rad: 0.75,
        next_waypoint: 3,
        _pad: 0,
    }
}

pub fn mission_status(tick: u64) -> MissionStatus {
    MissionStatus::new(stamp(tick), 2, 5)
}

pub fn run_control(kind: ControlKind, node: NodeId) -> RunControl {
    let mut r = RunControl::new(kind, node, -7, u64::MAX - 1);
    r.stamp = stamp(99);
    r
}
