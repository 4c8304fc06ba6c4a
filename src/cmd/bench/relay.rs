//! The raw bus round trip of `bikeloop bench`: sim -> estimator -> controller -> sim over
//! the same three hops with the same message types, but no node work; and
//! `bikeloop bench-relay`, the hidden helper process that forwards each hop.

use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::bail;
use bus::{Bus, Topic};

use crate::cli::BenchRelayArgs;
use crate::launch::launcher::new_run_id;

/// Round trips sim -> relay 1 -> relay 2 -> sim, in microseconds.
pub fn raw_round_trips(n: usize) -> anyhow::Result<Vec<f64>> {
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
        "estimator" => hop::<bus::Odometry, _>(&bus, args.count, bus::PoseEstimate::zeroed()),
        "controller" => hop::<bus::PoseEstimate, _>(&bus, args.count, bus::Command::zeroed()),
        other => bail!("unknown hop {other:?}"),
    }
}

/// Forwards `count` messages of type `In` as copies of `blank` with the same tick, each on
/// its type's topic.
fn hop<In: bus::Message, Out: bus::Message>(
    bus: &Bus,
    count: usize,
    blank: Out,
) -> anyhow::Result<ExitCode> {
    let mut input = bus.subscriber::<In>(In::TOPIC)?;
    let mut output = bus.publisher::<Out>(Out::TOPIC)?;
    forward(&mut input, count, |m| {
        let mut out = blank;
        *out.stamp_mut() = bus::Stamp::new(m.stamp().tick, m.stamp().sim_time_s);
        output.send(out)
    })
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
