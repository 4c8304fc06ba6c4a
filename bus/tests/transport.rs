//! The transport over real iceoryx2 shared memory, two `Bus` instances in one process:
//! round trips, validation at the subscriber, drop counting, blocking waits, isolation
//! and the latched Path.

mod common;

use std::time::{Duration, Instant};

use bus::*;
use common::*;

/// Sends `msg` from one bus and receives it on another; returns what arrived.
fn round_trip<T: Message + PartialEq>(run: &TestRun, msg: T) -> T {
    let a = Bus::open(&run.id, "a").unwrap();
    let b = Bus::open(&run.id, "b").unwrap();
    let mut sub = b.subscriber::<T>(T::TOPIC).unwrap();
    let mut publisher = a.publisher::<T>(T::TOPIC).unwrap();
    publisher.send(msg).unwrap();
    publisher.send(msg).unwrap();
    let first = sub.recv_timeout(SHORT).unwrap().expect("first message");
    let second = sub.recv_timeout(SHORT).unwrap().expect("second message");
    assert_eq!(first.stamp().seq, 0);
    assert_eq!(second.stamp().seq, 1);
    assert_eq!(sub.try_recv().unwrap(), None);
    assert_eq!(
        sub.counters(),
        TopicCounters {
            sent: 0,
            received: 2,
            dropped: 0,
            rejected: 0
        }
    );
    assert_eq!(publisher.counters().sent, 2);
    assert_eq!(publisher.next_seq(), 2);
    first
}

/// Compares two messages bit for bit (PartialEq would call -0.0 == 0.0).
fn same_bytes<T: Copy>(a: &T, b: &T) -> bool {
    let n = size_of::<T>();
    // SAFETY: the message types are plain old data without padding (checked at compile time).
    let (a, b) = unsafe {
        (
            std::slice::from_raw_parts(a as *const T as *const u8, n),
            std::slice::from_raw_parts(b as *const T as *const u8, n),
        )
    };
    a == b
}

#[test]
fn every_message_type_round_trips_bit_for_bit() {
    fn check<T: Message + PartialEq>(tag: &str, mut msg: T) {
        let run = TestRun::new(tag);
        let got = round_trip(&run, msg);
        msg.stamp_mut().seq = 0;
        assert!(same_bytes(&got, &msg), "{tag}: {got:?} != {msg:?}");
    }
    let mut odo = odometry(11);
    odo.v_mps = -0.0;
    check("odo", odo);
    check("scan", lidar_scan(12));
    check("pose", pose_estimate(13));
    check("path", path(14, 3));
    check("cmd", command(15));
    check("replan", replan_request(16));
    check(
        "ctl",
        run_control(ControlKind::Heartbeat, NodeId::Estimator),
    );
}

#[test]
fn invalid_messages_are_counted_and_skipped_not_returned() {
    let run = TestRun::new("rej");
    let a = Bus::open(&run.id, "a").unwrap();
    let b = Bus::open(&run.id, "b").unwrap();
    let mut sub = b.subscriber::<LidarScan>(Topic::LidarScan).unwrap();
    let mut publisher = a.publisher::<LidarScan>(Topic::LidarScan).unwrap();

    let mut nan = lidar_scan(1);
    nan.observations[0].range_m = f64::NAN;
    nan.stamp.seq = 0;
    let mut count = lidar_scan(2);
    count.n_observations = 99;
    count.stamp.seq = 1;
    let mut good = lidar_scan(3);
    good.stamp.seq = 2;
    // `send` refuses invalid messages at the source...
    assert!(matches!(
        publisher.send(nan),
        Err(BusError::InvalidMessage(_))
    ));
    assert_eq!(publisher.counters().sent, 0);
    // ...so a faulty writer is simulated with `send_raw`.
    publisher.send_raw(nan).unwrap();
    publisher.send_raw(count).unwrap();
    publisher.send_raw(good).unwrap();

    let got = sub.recv_timeout(SHORT).unwrap().expect("the valid scan");
    assert_eq!(got.stamp.tick, 3);
    assert_eq!(sub.try_recv().unwrap(), None);
    assert_eq!(
        sub.counters(),
        TopicCounters {
            sent: 0,
            received: 1,
            dropped: 0,
            rejected: 2
        }
    );
    let first = sub.take_first_rejection().expect("first rejection kept");
    assert_eq!(
        (first.topic, first.tick, first.seq),
        (Topic::LidarScan, 1, 0)
    );
    assert!(matches!(first.error, InvalidMessage::NonFinite { .. }));
    assert_eq!(sub.take_first_rejection(), None, "reported once");

    // Unknown enum codes too.
    let mut ctl_sub = b.subscriber::<RunControl>(Topic::RunControl).unwrap();
    let mut ctl_pub = a.publisher::<RunControl>(Topic::RunControl).unwrap();
    let mut bad = run_control(ControlKind::Stop, NodeId::Launcher);
    bad.kind = 42;
    ctl_pub.send_raw(bad).unwrap();
    assert_eq!(
        ctl_sub.recv_timeout(Duration::from_millis(50)).unwrap(),
        None
    );
    assert_eq!(ctl_sub.counters().rejected, 1);
    assert!(matches!(
        ctl_sub.take_first_rejection().map(|r| r.error),
        Some(InvalidMessage::UnknownCode { value: 42, .. })
    ));
}

#[test]
fn seq_gaps_are_counted_as_drops() {
    let run = TestRun::new("gap");
    let a = Bus::open(&run.id, "a").unwrap();
    let b = Bus::open(&run.id, "b").unwrap();
    let mut sub = b.subscriber::<Command>(Topic::Command).unwrap();
    let mut publisher = a.publisher::<Command>(Topic::Command).unwrap();
    for seq in [0, 1, 5, 6, 10] {
        let mut c = command(seq);
        c.stamp.seq = seq;
        publisher.send_raw(c).unwrap();
    }
    let mut seqs = Vec::new();
    while let Some(c) = sub.try_recv().unwrap() {
        seqs.push(c.stamp.seq);
    }
    assert_eq!(seqs, [0, 1, 5, 6, 10]);
    assert_eq!(sub.counters().dropped, 3 + 3);
    assert_eq!(sub.counters().received, 5);

    // Overflowing the queue (16) overwrites the oldest samples: the subscriber sees the
    // gap. The publisher never blocks. (One publisher per topic: the first goes first.)
    drop(publisher);
    let mut sub2 = b.subscriber::<Command>(Topic::Command).unwrap();
    let mut p2 = a.publisher::<Command>(Topic::Command).unwrap();
    for k in 0..40 {
        p2.send(command(k)).unwrap();
    }
    let mut got = 0;
    while sub2.try_recv().unwrap().is_some() {
        got += 1;
    }
    let q = Topic::Command.qos().subscriber_max_buffer_size as u64;
    assert_eq!(got, q);
    assert_eq!(sub2.counters().dropped, 40 - q);
}

#[test]
fn a_topic_admits_one_publisher_per_node_that_publishes_on_it() {
    // The run's services are created by its launcher with these limits; a stray process
    // that opens them cannot add a publisher once the run's own are there.
    let run = TestRun::new("limits");
    let launcher = Bus::open(&run.id, "launcher").unwrap();
    let services = launcher.create_run_services().unwrap();
    let controller = Bus::open(&run.id, "controller").unwrap();
    let _command = controller.publisher::<Command>(Topic::Command).unwrap();
    assert_eq!(services.publisher_count(Topic::Command), 1);
    let stray = Bus::open(&run.id, "stray").unwrap();
    let refused = stray.publisher::<Command>(Topic::Command).unwrap_err();
    assert!(
        refused
            .to_string()
            .contains("ExceedsMaxSupportedPublishers"),
        "{refused}"
    );
    let _control: Vec<_> = (0..Topic::RunControl.publishers().len())
        .map(|_| stray.publisher::<RunControl>(Topic::RunControl).unwrap())
        .collect();
    assert!(stray.publisher::<RunControl>(Topic::RunControl).is_err());
    // A second launcher of the run finds its services taken.
    assert!(matches!(
        stray.create_run_services(),
        Err(BusError::ServiceExists { .. })
    ));
}

#[test]
fn recv_timeout_sleeps_for_about_the_timeout_without_burning_cpu() {
    let run = TestRun::new("idle");
    let a = Bus::open(&run.id, "a").unwrap();
    let b = Bus::open(&run.id, "b").unwrap();
    let _publisher = a.publisher::<Odometry>(Topic::Odometry).unwrap();
    let mut sub = b.subscriber::<Odometry>(Topic::Odometry).unwrap();
    let timeout = Duration::from_millis(300);
    let cpu0 = thread_cpu_ns();
    let t0 = Instant::now();
    assert_eq!(sub.recv_timeout(timeout).unwrap(), None);
    let wall = t0.elapsed();
    let cpu = Duration::from_nanos(thread_cpu_ns() - cpu0);
    assert!(wall >= timeout, "returned early after {wall:?}");
    assert!(
        wall < timeout + Duration::from_millis(200),
        "overslept: {wall:?}"
    );
    // A spinning wait would use ~300 ms of CPU.
    assert!(
        cpu < Duration::from_millis(30),
        "waiting used {cpu:?} of CPU"
    );
}

#[test]
fn wait_any_wakes_on_either_subscriber_and_times_out_when_idle() {
    let run = TestRun::new("any");
    let b = Bus::open(&run.id, "sim").unwrap();
    let mut cmd = b.subscriber::<Command>(Topic::Command).unwrap();
    let mut ctl = b.subscriber::<RunControl>(Topic::RunControl).unwrap();

    let t0 = Instant::now();
    let cpu0 = thread_cpu_ns();
    assert!(!wait_any(&[&cmd, &ctl], Duration::from_millis(150)).unwrap());
    assert!(t0.elapsed() >= Duration::from_millis(150));
    assert!(Duration::from_nanos(thread_cpu_ns() - cpu0) < Duration::from_millis(30));

    // A publisher in another thread (own Bus) sends a Stop after 50 ms.
    let id = run.id.clone();
    let sender = std::thread::spawn(move || {
        let a = Bus::open(&id, "launcher").unwrap();
        let mut p = a.publisher::<RunControl>(Topic::RunControl).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        p.send(run_control(ControlKind::Stop, NodeId::Launcher))
            .unwrap();
        std::thread::sleep(Duration::from_millis(200));
    });
    let t0 = Instant::now();
    assert!(wait_any(&[&cmd, &ctl], Duration::from_secs(5)).unwrap());
    assert!(
        t0.elapsed() < Duration::from_secs(1),
        "woke late: {:?}",
        t0.elapsed()
    );
    assert_eq!(cmd.try_recv().unwrap(), None);
    let stop = ctl.try_recv().unwrap().expect("the stop");
    assert_eq!(stop.control_kind(), Ok(ControlKind::Stop));
    sender.join().unwrap();

    // Already-queued data returns at once, also through the one-subscriber path.
    let a = Bus::open(&run.id, "ctl").unwrap();
    let mut p = a.publisher::<Command>(Topic::Command).unwrap();
    p.send(command(1)).unwrap();
    let t0 = Instant::now();
    assert!(wait_any(&[&cmd], Duration::from_secs(5)).unwrap());
    assert!(wait_any(&[&ctl, &cmd], Duration::from_secs(5)).unwrap());
    assert!(t0.elapsed() < Duration::from_millis(100));
    assert_eq!(cmd.try_recv().unwrap().map(|c| c.stamp.tick), Some(1));
}

#[test]
fn two_run_ids_are_isolated_even_with_different_payload_types_on_one_topic() {
    let run_a = TestRun::new("isoA");
    let run_b = TestRun::new("isoB");
    let a1 = Bus::open(&run_a.id, "one").unwrap();
    let a2 = Bus::open(&run_a.id, "two").unwrap();
    let b1 = Bus::open(&run_b.id, "one").unwrap();
    let b2 = Bus::open(&run_b.id, "two").unwrap();
    // Same service name "odometry", different payload types: would be IncompatibleTypes
    // within one run.
    let mut pa = a1.publisher::<Odometry>(Topic::Odometry).unwrap();
    let mut sa = a2.subscriber::<Odometry>(Topic::Odometry).unwrap();
    let mut pb = b1.publisher::<PoseEstimate>(Topic::Odometry).unwrap();
    let mut sb = b2.subscriber::<PoseEstimate>(Topic::Odometry).unwrap();
    assert!(matches!(
        a2.subscriber::<PoseEstimate>(Topic::Odometry),
        Err(BusError::Iceoryx { .. })
    ));
    assert_eq!((pa.subscriber_count(), pb.subscriber_count()), (1, 1));
    pa.send(odometry(1)).unwrap();
    pb.send(pose_estimate(2)).unwrap();
    pb.send(pose_estimate(3)).unwrap();
    assert_eq!(
        sa.recv_timeout(SHORT).unwrap().map(|m| m.stamp.tick),
        Some(1)
    );
    assert_eq!(
        sb.recv_timeout(SHORT).unwrap().map(|m| m.stamp.tick),
        Some(2)
    );
    assert_eq!(
        sb.recv_timeout(SHORT).unwrap().map(|m| m.stamp.tick),
        Some(3)
    );
    assert_eq!(sa.try_recv().unwrap(), None);
    assert_eq!(a1.run_id(), run_a.id);
    assert_eq!(b2.node_name(), "two");
}

#[test]
fn latched_path_reaches_a_late_subscriber() {
    let run = TestRun::new("latch");
    let planner = Bus::open(&run.id, "planner").unwrap();
    let mut publisher = planner.publisher::<Path>(Topic::Path).unwrap();
    publisher.send(path(0, 1)).unwrap();
    publisher.send(path(0, 2)).unwrap();

    let controller = Bus::open(&run.id, "controller").unwrap();
    let mut late = controller.subscriber::<Path>(Topic::Path).unwrap();
    assert_eq!(late.publisher_count(), 1);
    // The planner's idle loop: connect newcomers, deliver the history, wake them.
    publisher.update_connections().unwrap();
    let t0 = Instant::now();
    let got = late
        .recv_timeout(Duration::from_secs(2))
        .unwrap()
        .expect("latched path");
    assert!(
        t0.elapsed() < Duration::from_millis(500),
        "woke late: {:?}",
        t0.elapsed()
    );
    assert_eq!(got.version, 2, "history 1 keeps only the latest plan");
    assert!(same_bytes(&got, &{
        let mut p = path(0, 2);
        p.stamp.seq = 1;
        p
    }));
    assert_eq!(late.try_recv().unwrap(), None);
    // Joining late is not a loss on a latched topic.
    assert_eq!(late.counters().dropped, 0);
    publisher.send(path(5, 3)).unwrap();
    assert_eq!(
        late.recv_timeout(SHORT).unwrap().map(|p| p.version),
        Some(3)
    );
    assert_eq!(
        late.counters(),
        TopicCounters {
            sent: 0,
            received: 2,
            dropped: 0,
            rejected: 0
        }
    );
}

#[test]
fn bad_node_names_and_run_ids_are_errors() {
    assert!(matches!(
        Bus::open("bad_id", "sim"),
        Err(BusError::InvalidRunId { .. })
    ));
    let run = TestRun::new("name");
    assert!(matches!(
        Bus::open(&run.id, &"n".repeat(1000)),
        Err(BusError::InvalidNodeName { .. })
    ));
}
