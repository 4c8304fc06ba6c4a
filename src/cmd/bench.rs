//! `bikeloop bench`: how fast the seed mission runs in process and as four processes, next
//! to the raw cost of the bus: a round trip over the same three hops
//! (sim -> estimator -> controller -> sim) with the same message types, measured here, in
//! the same invocation, on the same machine. It prints absolute figures and ratios.
//!
//! `bikeloop bench relay` is the hidden helper process of that round trip.

use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use bus::{Bus, Topic};
use runtime::mission::{run_in_process, run_in_process_observed};
use runtime::scenario::Scenario;

use crate::cli::{BenchArgs, BenchRelayArgs};
use crate::launch::launcher::{LaunchOptions, new_run_id, run_multi_process};
use crate::output::print_stdout;

/// Runs `bikeloop bench`.
pub fn run(args: &BenchArgs) -> anyhow::Result<ExitCode> {
    let (scenario, _) = Scenario::load_or_seed(args.scenario.as_deref())?;
    if args.runs == 0 || args.round_trips == 0 {
        bail!("--runs and --round-trips must be at least 1");
    }
    let mut report = String::new();
    use std::fmt::Write as _;

    // In process, without and with recording to a file (the default of `bikeloop run`;
    // flush and footer included). The two are interleaved run by run, so that a slow spell
    // of the machine falls on both.
    let record_dir = tempfile_dir("recorded")?;
    let (mut in_process, mut recorded) = (Vec::new(), Vec::new());
    // Of the recorded runs: opening the stream (static world, blueprint), and closing it
    // (the last flush, the writer catching up, the footer).
    let (mut opening, mut closing) = (Vec::new(), Vec::new());
    let mut sim_time_s = 0.0;
    let mut ticks = 0;
    let mut recording_bytes = 0;
    for _ in 0..args.runs {
        let started = Instant::now();
        let outcome = run_in_process(&scenario)?;
        in_process.push(started.elapsed().as_secs_f64());
        sim_time_s = outcome.sim_time_s;
        ticks = outcome.ticks;

        let file = record_dir.join("recording.rrd");
        let target = record::Target {
            file: Some(file.clone()),
            connect: None,
        };
        let started = Instant::now();
        let mut recorder = record::MissionRecorder::open(&scenario, &target, "bench")?;
        let opened_s = started.elapsed().as_secs_f64();
        run_in_process_observed(&scenario, &mut recorder)?;
        let ran_s = started.elapsed().as_secs_f64();
        recorder.close()?;
        let total_s = started.elapsed().as_secs_f64();
        recorded.push(total_s);
        opening.push(opened_s);
        closing.push(total_s - ran_s);
        recording_bytes = std::fs::metadata(&file).map_or(0, |m| m.len());
    }
    let control_ticks = (sim_time_s * scenario.sim.control_rate_hz).round().max(1.0);
    let in_process_s = median(&mut in_process);
    let recorded_s = median(&mut recorded);
    let recording_line = format!(
        "in-process          {:>9.1} ms  +{:.1}% ({:.1} us per control tick; open {:.1} ms, close {:.1} ms), file {:.1} MB",
        recorded_s * 1e3,
        (recorded_s / in_process_s - 1.0) * 100.0,
        (recorded_s - in_process_s) / control_ticks * 1e6,
        median(&mut opening) * 1e3,
        median(&mut closing) * 1e3,
        recording_bytes as f64 / 1e6
    );
    let _ = writeln!(
        report,
        "bikeloop bench: mission `{}`, {sim_time_s:.2} s sim time, {ticks} physics steps, {control_ticks} control ticks; median of {} runs",
        scenario.name, args.runs
    );
    let in_process_per_tick_us = in_process_s / control_ticks * 1e6;
    let _ = writeln!(
        report,
        "  in-process          {:>9.1} ms  {:>8.0}x real time   {:>7.1} us per control tick",
        in_process_s * 1e3,
        sim_time_s / in_process_s,
        in_process_per_tick_us
    );
    if args.in_process_only {
        let _ = std::fs::remove_dir_all(&record_dir);
        let _ = writeln!(
            report,
            "  recording: with recording.rrd (budget: +25% of the run's wall time):\n    {recording_line}"
        );
        print_stdout(&report)?;
        return Ok(ExitCode::SUCCESS);
    }

    // Multi-process, lockstep, without and with every node recording its part (merged at
    // the end), interleaved the same way.
    let out_dir = tempfile_dir("plain")?;
    let multi = multi_process_medians(&scenario, &out_dir, &record_dir, args.runs)?;
    let _ = std::fs::remove_dir_all(&out_dir);
    let _ = std::fs::remove_dir_all(&record_dir);
    let [
        multi_total_s,
        multi_loop_s,
        multi_total_recorded_s,
        multi_loop_recorded_s,
    ] = multi;

    // The raw bus: three hops, same messages.
    let mut round_trips_us = raw_round_trips(args.round_trips)?;
    round_trips_us.sort_by(f64::total_cmp);
    let rt_p50 = percentile(&round_trips_us, 0.5);
    let rt_p99 = percentile(&round_trips_us, 0.99);
    let per_tick_us = multi_loop_s / control_ticks * 1e6;

    let _ = writeln!(
        report,
        "  multi-process loop  {:>9.1} ms  {:>8.0}x real time   {:>7.1} us per control tick",
        multi_loop_s * 1e3,
        sim_time_s / multi_loop_s,
        per_tick_us
    );
    let _ = writeln!(
        report,
        "  multi-process total {:>9.1} ms  {:>8.0}x real time   (with process start-up and handshake)",
        multi_total_s * 1e3,
        sim_time_s / multi_total_s
    );
    let _ = writeln!(
        report,
        "  raw bus round trip (3 hops, {} trips): p50 {rt_p50:.1} us, p99 {rt_p99:.1} us",
        args.round_trips
    );
    let _ = writeln!(
        report,
        "  per-tick cost / raw round trip: {:.2} (the rest is the node work: {:.1} us in-process)",
        per_tick_us / rt_p50,
        in_process_per_tick_us
    );
    let _ = writeln!(
        report,
        "  recording: the figures above record nothing; with recording.rrd (budget: +25% of the run's wall time):"
    );
    let _ = writeln!(report, "    {recording_line}");
    let _ = writeln!(
        report,
        "    multi-process loop  {:>9.1} ms  +{:.1}%",
        multi_loop_recorded_s * 1e3,
        (multi_loop_recorded_s / multi_loop_s - 1.0) * 100.0
    );
    let _ = writeln!(
        report,
        "    multi-process total {:>9.1} ms  +{:.1}% (with the merge of the four parts)",
        multi_total_recorded_s * 1e3,
        (multi_total_recorded_s / multi_total_s - 1.0) * 100.0
    );
    print_stdout(&report)?;
    Ok(ExitCode::SUCCESS)
}

/// Median wall times of `runs` multi-process runs, each without recording (in `plain_dir`)
/// and then with (in `recorded_dir`): [whole run, the lockstep loop alone, the same two
/// recorded] [s].
fn multi_process_medians(
    scenario: &Scenario,
    plain_dir: &std::path::Path,
    recorded_dir: &std::path::Path,
    runs: usize,
) -> anyhow::Result<[f64; 4]> {
    let mut times: [Vec<f64>; 4] = Default::default();
    for _ in 0..runs {
        for (record, out_dir) in [(false, plain_dir), (true, recorded_dir)] {
            let options = LaunchOptions {
                run_id: new_run_id(),
                external: Vec::new(),
                startup_timeout: shell::protocol::STARTUP_TIMEOUT,
                realtime_speed: None,
                record,
                connect: None,
            };
            let started = Instant::now();
            let launched = run_multi_process(scenario, out_dir, &options)?;
            let k = if record { 2 } else { 0 };
            times[k].push(started.elapsed().as_secs_f64());
            times[k + 1].push(launched.loop_wall_time_s);
        }
    }
    Ok(times.map(|mut t| median(&mut t)))
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    percentile(values, 0.5)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn tempfile_dir(what: &str) -> anyhow::Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("bikeloop-bench-{}-{what}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}

/// Round trips sim -> relay 1 -> relay 2 -> sim, in microseconds.
fn raw_round_trips(n: usize) -> anyhow::Result<Vec<f64>> {
    let run_id = new_run_id();
    bus::remove_run_resources(&run_id)?;
    let result = (|| -> anyhow::Result<Vec<f64>> {
        let bus = Bus::open(&run_id, "bench")?;
        let mut odometry_out = bus.publisher::<bus::Odometry>(Topic::Odometry)?;
        let mut command_in = bus.subscriber::<bus::Command>(Topic::Command)?;
        let exe = std::env::current_exe()?;
        let mut relays = crate::launch::supervisor::Supervisor::default();
        for hop in ["estimator", "controller"] {
            let mut command = Command::new(&exe);
            command
                .args(["bench-relay", "--run-id", &run_id, "--hop", hop, "--count"])
                .arg(n.to_string());
            command.stdin(Stdio::null()).stdout(Stdio::null());
            relays.spawn(hop, command)?;
        }
        if !command_in.wait_for_publisher(Duration::from_secs(10))?
            || !odometry_out.wait_for_subscribers(1, Duration::from_secs(10))?
        {
            bail!("the bench relays did not start");
        }
        // Let the relays attach before the first message (the ready handshake, simplified).
        std::thread::sleep(Duration::from_millis(200));
        let mut trips = Vec::with_capacity(n);
        for tick in 0..n as u64 {
            let mut message = bus::Odometry::zeroed();
            message.stamp = bus::Stamp::new(tick, tick as f64 * 0.02);
            let started = Instant::now();
            odometry_out.send(message)?;
            loop {
                match command_in.recv_timeout(Duration::from_secs(5))? {
                    Some(command) if command.stamp.tick == tick => break,
                    Some(_) => {}
                    None => bail!("round trip {tick} timed out"),
                }
            }
            trips.push(started.elapsed().as_secs_f64() * 1e6);
        }
        relays.stop_all(Duration::from_secs(2));
        Ok(trips)
    })();
    let _ = bus::remove_run_resources(&run_id);
    result
}

/// `bikeloop bench-relay`: forwards Odometry -> PoseEstimate (hop `estimator`) or
/// PoseEstimate -> Command (hop `controller`), `count` times, keeping the tick.
pub fn relay(args: &BenchRelayArgs) -> anyhow::Result<ExitCode> {
    let bus = Bus::open(&args.run_id, &format!("bench-{}", args.hop))?;
    match args.hop.as_str() {
        "estimator" => {
            let mut input = bus.subscriber::<bus::Odometry>(Topic::Odometry)?;
            let mut output = bus.publisher::<bus::PoseEstimate>(Topic::PoseEstimate)?;
            forward(&mut input, args.count, |m| {
                let mut out = bus::PoseEstimate::zeroed();
                out.stamp = bus::Stamp::new(m.stamp.tick, m.stamp.sim_time_s);
                output.send(out)
            })
        }
        "controller" => {
            let mut input = bus.subscriber::<bus::PoseEstimate>(Topic::PoseEstimate)?;
            let mut output = bus.publisher::<bus::Command>(Topic::Command)?;
            forward(&mut input, args.count, |m| {
                let mut out = bus::Command::zeroed();
                out.stamp = bus::Stamp::new(m.stamp.tick, m.stamp.sim_time_s);
                output.send(out)
            })
        }
        other => bail!("unknown hop {other:?}"),
    }
}

fn forward<T: bus::Message>(
    input: &mut bus::Subscriber<T>,
    count: usize,
    mut send: impl FnMut(&T) -> Result<(), bus::BusError>,
) -> anyhow::Result<ExitCode> {
    if !input.wait_for_publisher(Duration::from_secs(10))? {
        bail!("no publisher");
    }
    let mut done = 0;
    while done < count {
        match input.recv_timeout(Duration::from_secs(10))? {
            Some(message) => {
                send(&message)?;
                done += 1;
            }
            None => bail!("relay timed out after {done} messages"),
        }
    }
    Ok(ExitCode::SUCCESS)
}
