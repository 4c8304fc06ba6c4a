//! Criterion benchmarks of the sim core: one physics step (all four stages) while driving a
//! circle on the seed scenario, and one 360-beam lidar scan with the six seed posts.
//! (The whole-mission benchmark belongs to the runner.)

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use sim::{DriveCommand, SimConfig, SimWorld, seed_scenario};

fn cruising_world() -> SimWorld {
    let config = SimConfig::default();
    let mut world =
        SimWorld::new(&config, seed_scenario::start_pose(), 7).expect("the seed config is valid");
    world.set_command(DriveCommand::new(5.0, 0.1));
    // A 50 m circle around (0, 60) that clears every seed post. Reach cruising speed first, so the tyres and the wheel solve are in their usual regime.
    for _ in 0..600 {
        world.step().expect("a finite step");
    }
    world
}

fn physics_step(c: &mut Criterion) {
    let mut world = cruising_world();
    c.bench_function("physics_step", |b| {
        b.iter(|| {
            world.step().expect("a finite step");
            black_box(world.tick())
        })
    });
}

fn lidar_scan(c: &mut Criterion) {
    let mut world = cruising_world();
    c.bench_function("lidar_scan_360_beams", |b| {
        b.iter(|| black_box(world.scan_lidar()))
    });
}

criterion_group!(benches, physics_step, lidar_scan);
criterion_main!(benches);
