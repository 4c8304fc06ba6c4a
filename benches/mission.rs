//! Criterion benchmark of the whole seed mission in one process (sim, EKF, planner,
//! controller in lockstep), recording off. Prints the time per mission; the real-time
//! factor is the mission's sim time (about 72 s) divided by it.
//!
//! `cargo bench --bench mission`

use criterion::{Criterion, criterion_group, criterion_main};
use runtime::mission::run_in_process;
use runtime::scenario::Scenario;

fn seed_mission(c: &mut Criterion) {
    let scenario = Scenario::seed().expect("the built-in seed scenario parses");
    let sim_time_s = run_in_process(&scenario)
        .expect("seed mission runs")
        .sim_time_s;
    let mut group = c.benchmark_group("mission");
    group.sample_size(10);
    group.bench_function(
        format!("seed_in_process ({sim_time_s:.1} s sim time)"),
        |b| b.iter(|| run_in_process(std::hint::black_box(&scenario)).expect("seed mission runs")),
    );
    group.finish();
}

criterion_group!(benches, seed_mission);
criterion_main!(benches);
