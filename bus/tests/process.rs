//! Across processes: the test binary re-runs itself (`peer_main`, selected by the
//! `BUS_PEER_ROLE` environment variable) as the other node. Lossless lockstep with the
//! ready handshake, cleanup after `kill -9`, SIGTERM's default action, and (ignored, for
//! `--release -- --ignored --nocapture`) the ping-pong latency measurement.

mod common;

use std::io::{BufRead, BufReader, Lines};
use std::os::unix::process::ExitStatusExt;
use std::process::{Child, ChildStdout, Command as Process, Stdio};
use std::time::{Duration, Instant};

use bus::*;
use common::*;

const ROLE: &str = "BUS_PEER_ROLE";
const RUN: &str = "BUS_PEER_RUN";
const COUNT: &str = "BUS_PEER_COUNT";
const LOCKSTEP_TICKS: u64 = 10_000;
const STEP: Duration = Duration::from_secs(5);

/// A peer process, killed if the test ends before it exits.
struct Peer {
    child: Child,
    lines: Lines<BufReader<ChildStdout>>,
}

impl Peer {
    fn spawn(role: &str, run: &TestRun, count: u64) -> Peer {
        let mut child = Process::new(std::env::current_exe().unwrap())
            .args([
                "peer_main",
                "--exact",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(ROLE, role)
            .env(RUN, &run.id)
            .env(COUNT, count.to_string())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let lines = BufReader::new(child.stdout.take().unwrap()).lines();
        Peer { child, lines }
    }

    /// What follows `tag` on the first stdout line containing it (libtest may have
    /// printed `test peer_main ... ` before it on the same line).
    fn expect_line(&mut self, tag: &str) -> String {
        for line in self.lines.by_ref() {
            let line = line.unwrap();
            if let Some(at) = line.find(tag) {
                return line[at + tag.len()..].trim().to_owned();
            }
        }
        panic!("peer exited without printing {tag:?}");
    }

    fn signal(&self, name: &str) {
        let ok = Process::new("kill")
            .args([&format!("-{name}"), &self.child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill -{name} failed");
    }

    fn wait(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let t0 = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(
                t0.elapsed() < timeout,
                "peer did not exit within {timeout:?}"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Waits for a RunControl of `kind` from `node`.
fn expect_control(sub: &mut Subscriber<RunControl>, kind: ControlKind, node: NodeId) {
    let deadline = Instant::now() + STEP;
    while Instant::now() < deadline {
        if let Some(m) = sub.recv_timeout(STEP).unwrap()
            && m.control_kind() == Ok(kind)
            && m.node_id() == Ok(node)
        {
            return;
        }
    }
    panic!("no {kind:?} from {node:?}");
}

/// The sim's end of the lockstep tests: run control both ways, odometry out, commands in.
struct SimSide {
    control_in: Subscriber<RunControl>,
    control_out: Publisher<RunControl>,
    odometry_out: Publisher<Odometry>,
    command_in: Subscriber<Command>,
    /// Last, so that it is dropped after the ports (as the tests' locals were).
    _bus: Bus,
}

impl SimSide {
    fn open(run: &TestRun) -> Self {
        let bus = Bus::open(&run.id, "sim").unwrap();
        Self {
            control_in: bus.subscriber(Topic::RunControl).unwrap(),
            control_out: bus.publisher(Topic::RunControl).unwrap(),
            odometry_out: bus.publisher(Topic::Odometry).unwrap(),
            command_in: bus.subscriber(Topic::Command).unwrap(),
            _bus: bus,
        }
    }

    /// The handshake: the peer has its ports, saw our publisher, attached, then said Ready.
    fn wait_for_ready_peer(&mut self) {
        expect_control(&mut self.control_in, ControlKind::Ready, NodeId::Controller);
        assert!(self.command_in.wait_for_publisher(STEP).unwrap());
    }

    fn stop(&mut self) {
        self.control_out
            .send(RunControl::new(ControlKind::Stop, NodeId::Launcher, 0, 0))
            .unwrap();
    }
}

/// The sim side of the lockstep: odometry out, the command of the same tick back.
#[test]
fn lockstep_across_processes_is_lossless_and_bit_identical() {
    let run = TestRun::new("lock");
    let mut sim = SimSide::open(&run);

    let mut peer = Peer::spawn("lockstep", &run, LOCKSTEP_TICKS);
    sim.wait_for_ready_peer();
    assert_eq!(sim.odometry_out.subscriber_count(), 1);

    for k in 0..LOCKSTEP_TICKS {
        let odo = odometry(k);
        sim.odometry_out.send(odo).unwrap();
        let cmd = loop {
            let c = sim
                .command_in
                .recv_timeout(STEP)
                .unwrap()
                .expect("command in time");
            if c.stamp.tick == k {
                break c;
            }
        };
        // The peer echoes what it received: the bits must survive both hops.
        assert_eq!(cmd.v_mps.to_bits(), odo.v_mps.to_bits(), "tick {k}");
        assert_eq!(cmd.omega_radps.to_bits(), odo.omega_radps.to_bits());
        assert_eq!(
            cmd.stamp.sim_time_s.to_bits(),
            odo.stamp.sim_time_s.to_bits()
        );
        assert_eq!(cmd.stamp.seq, k);
    }
    sim.stop();
    let peer_counters = peer.expect_line("COUNTERS");
    assert!(peer.wait(STEP).success());

    assert_eq!(
        sim.command_in.counters(),
        TopicCounters {
            sent: 0,
            received: LOCKSTEP_TICKS,
            dropped: 0,
            rejected: 0
        }
    );
    assert_eq!(sim.odometry_out.counters().sent, LOCKSTEP_TICKS);
    assert_eq!(
        peer_counters,
        format!("received={LOCKSTEP_TICKS} dropped=0 rejected=0 sent={LOCKSTEP_TICKS}")
    );
}

#[test]
fn resources_of_a_killed_process_are_removed_and_the_run_id_is_reusable() {
    let run = TestRun::new("kill");
    let mut peer = Peer::spawn("hold", &run, 0);
    peer.expect_line("READY");
    let before = leftover_files(&run.id);
    assert!(
        before.iter().any(|p| p.starts_with("/dev/shm")),
        "{before:?}"
    );
    assert!(
        before.iter().any(|p| p.starts_with(bus::runs_root())),
        "{before:?}"
    );

    peer.child.kill().unwrap(); // SIGKILL: nothing of the peer's cleanup runs
    let status = peer.wait(STEP);
    assert_eq!(status.signal(), Some(9));
    assert!(
        !leftover_files(&run.id).is_empty(),
        "kill -9 leaves files behind"
    );

    let report = remove_run_resources(&run.id).unwrap();
    assert_eq!(report.dead_nodes_removed, 1, "{report:?}");
    assert_eq!((report.dead_nodes_failed, report.alive_nodes), (0, 0));
    assert_eq!(leftover_files(&run.id), Vec::<std::path::PathBuf>::new());

    // Same run id, same topic, another payload type: works because nothing is left.
    let a = Bus::open(&run.id, "a").unwrap();
    let b = Bus::open(&run.id, "b").unwrap();
    let mut p = a.publisher::<PoseEstimate>(Topic::Odometry).unwrap();
    let mut s = b.subscriber::<PoseEstimate>(Topic::Odometry).unwrap();
    p.send(pose_estimate(4)).unwrap();
    assert_eq!(
        s.recv_timeout(SHORT).unwrap().map(|m| m.stamp.tick),
        Some(4)
    );
    // While nodes are alive, cleanup deletes nothing.
    let busy = remove_run_resources(&run.id).unwrap();
    assert_eq!(busy.alive_nodes, 2);
    assert!(busy.files_removed.is_empty());
    drop((p, s, a, b));
    remove_run_resources(&run.id).unwrap();
    assert_eq!(leftover_files(&run.id), Vec::<std::path::PathBuf>::new());
}

#[test]
fn sigterm_keeps_its_default_action_after_waiting() {
    let run = TestRun::new("term");
    let mut peer = Peer::spawn("term", &run, 0);
    peer.expect_line("READY");
    peer.signal("TERM");
    let status = peer.wait(STEP);
    assert_eq!(status.signal(), Some(15), "{status:?}");
}

/// Ping-pong round trip over two processes (sim -> peer -> sim), one topic each way.
#[test]
#[ignore = "measurement: cargo test -p bus --release -- --ignored --nocapture"]
fn perf_lockstep_round_trip() {
    const WARMUP: u64 = 1_000;
    const N: u64 = 10_000;
    for mode in ["recv_timeout", "wait_any"] {
        let run = TestRun::new("perf");
        let mut sim = SimSide::open(&run);
        let mut peer = Peer::spawn("lockstep", &run, WARMUP + N);
        sim.wait_for_ready_peer();

        let mut rtt_us = Vec::with_capacity(N as usize);
        let cpu0 = thread_cpu_ns();
        let t_all = Instant::now();
        for k in 0..WARMUP + N {
            let t0 = Instant::now();
            sim.odometry_out.send(odometry(k)).unwrap();
            let cmd = if mode == "wait_any" {
                loop {
                    assert!(wait_any(&[&sim.command_in, &sim.control_in], STEP).unwrap());
                    if let Some(c) = sim.command_in.try_recv().unwrap() {
                        break c;
                    }
                }
            } else {
                sim.command_in.recv_timeout(STEP).unwrap().expect("command")
            };
            assert_eq!(cmd.stamp.tick, k);
            if k >= WARMUP {
                rtt_us.push(t0.elapsed().as_secs_f64() * 1e6);
            }
        }
        let wall = t_all.elapsed();
        let cpu = Duration::from_nanos(thread_cpu_ns() - cpu0);
        sim.stop();
        peer.expect_line("COUNTERS");
        assert!(peer.wait(STEP).success());
        rtt_us.sort_by(f64::total_cmp);
        let q = |p: f64| rtt_us[((rtt_us.len() - 1) as f64 * p) as usize];
        println!(
            "PERF {mode}: {N} round trips, median {:.1} us, p90 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us; {:.0} round trips/s; sim-side cpu {:.0}% of wall",
            q(0.5),
            q(0.9),
            q(0.99),
            q(0.999),
            rtt_us[rtt_us.len() - 1],
            (WARMUP + N) as f64 / wall.as_secs_f64(),
            100.0 * cpu.as_secs_f64() / wall.as_secs_f64(),
        );
    }
}

/// Entry point of the peer processes; does nothing unless `BUS_PEER_ROLE` is set.
#[test]
#[ignore = "run by the other tests as a child process"]
fn peer_main() {
    let Ok(role) = std::env::var(ROLE) else {
        return;
    };
    let run_id = std::env::var(RUN).unwrap();
    let count: u64 = std::env::var(COUNT).unwrap().parse().unwrap();
    match role.as_str() {
        "lockstep" => peer_lockstep(&run_id, count),
        "hold" => peer_hold(&run_id),
        "term" => peer_term(&run_id),
        other => panic!("unknown role {other}"),
    }
}

/// The controller side: echo each odometry as a command of the same tick until Stop.
fn peer_lockstep(run_id: &str, expected: u64) {
    let bus = Bus::open(run_id, "controller").unwrap();
    let mut odo_sub = bus.subscriber::<Odometry>(Topic::Odometry).unwrap();
    let mut ctl_sub = bus.subscriber::<RunControl>(Topic::RunControl).unwrap();
    let mut cmd_pub = bus.publisher::<Command>(Topic::Command).unwrap();
    let mut ctl_pub = bus.publisher::<RunControl>(Topic::RunControl).unwrap();
    assert!(odo_sub.wait_for_publisher(STEP).unwrap());
    assert!(ctl_pub.wait_for_subscribers(1, STEP).unwrap());
    ctl_pub
        .send(RunControl::new(
            ControlKind::Ready,
            NodeId::Controller,
            0,
            0,
        ))
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    'run: while Instant::now() < deadline {
        if !wait_any(&[&odo_sub, &ctl_sub], STEP).unwrap() {
            continue;
        }
        while let Some(odo) = odo_sub.try_recv().unwrap() {
            let mut cmd = Command::zeroed();
            cmd.stamp = odo.stamp;
            cmd.v_mps = odo.v_mps;
            cmd.omega_radps = odo.omega_radps;
            cmd_pub.send(cmd).unwrap();
        }
        while let Some(ctl) = ctl_sub.try_recv().unwrap() {
            if ctl.control_kind() == Ok(ControlKind::Stop) {
                break 'run;
            }
        }
    }
    let c = odo_sub.counters();
    println!(
        "COUNTERS received={} dropped={} rejected={} sent={}",
        c.received,
        c.dropped,
        c.rejected,
        cmd_pub.counters().sent
    );
    assert_eq!(c.received, expected);
}

/// Holds a publisher and a subscriber until killed (gives up after 60 s).
fn peer_hold(run_id: &str) {
    let bus = Bus::open(run_id, "holder").unwrap();
    let mut p = bus.publisher::<Odometry>(Topic::Odometry).unwrap();
    let _s = bus.subscriber::<Command>(Topic::Command).unwrap();
    p.send(odometry(0)).unwrap();
    println!("READY");
    std::thread::sleep(Duration::from_secs(60));
}

/// Waits on a listener and on a wait set, then idles until SIGTERM (gives up after 60 s).
fn peer_term(run_id: &str) {
    let bus = Bus::open(run_id, "term").unwrap();
    let _p = bus.publisher::<Odometry>(Topic::Odometry).unwrap();
    let mut odo = bus.subscriber::<Odometry>(Topic::Odometry).unwrap();
    let ctl = bus.subscriber::<RunControl>(Topic::RunControl).unwrap();
    assert_eq!(odo.recv_timeout(Duration::from_millis(20)).unwrap(), None);
    assert!(!wait_any(&[&odo, &ctl], Duration::from_millis(20)).unwrap());
    println!("READY");
    // Keep waiting the iceoryx2 way while the signal arrives.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        let _ = wait_any(&[&odo, &ctl], Duration::from_millis(100));
    }
}
