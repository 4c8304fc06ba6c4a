//! `bikeloop plan [FILE]`: the mission's Dubins path, leg by leg, as a table or JSON, with
//! what the lidar sees along it and how close it comes to posts and walls ([`view`]);
//! `--svg FILE` also draws the world and the path ([`picture`]).

mod picture;
mod svg;
mod view;

use std::process::ExitCode;

use anyhow::Context;
use geometry::{Point, Pose};
use planner::{DubinsPath, MissionPlan};
use serde::Serialize;

use crate::cli::{Format, PlanArgs};
use crate::output::{print_stdout, write_atomically};
use runtime::scenario::Scenario;
use view::{Nearest, PathView, ViewShares};

/// Runs `bikeloop plan`.
pub fn run(args: &PlanArgs) -> anyhow::Result<ExitCode> {
    if let Some(svg) = &args.svg
        && svg.exists()
        && !args.force
    {
        anyhow::bail!(
            "--svg {}: the file exists; give another name, or --force to write over it",
            svg.display()
        );
    }
    let (scenario, source) = Scenario::load_or_seed(args.scenario.as_deref())?;
    for warning in scenario.warnings() {
        eprintln!("warning: {warning}");
    }
    let plan = MissionPlan::plan(&scenario.mission, &scenario.planner)
        .with_context(|| format!("planning the mission of {source}"))?;
    let path = plan.path();
    let view = PathView::new(&scenario, &path)
        .with_context(|| format!("looking along the path of {source}"))?;
    if let Some(svg) = &args.svg {
        let picture = picture::world_svg(&scenario, path.length_m(), &view);
        write_atomically(svg, picture.as_bytes())?;
    }
    let report = PlanReport::new(&scenario, &plan, &view);
    match args.format {
        Format::Json => print_stdout(&(serde_json::to_string_pretty(&report)? + "\n"))?,
        Format::Table => print_stdout(&report.table())?,
    }
    Ok(ExitCode::SUCCESS)
}

/// The JSON document `bikeloop plan --format json` prints.
#[derive(Debug, Serialize)]
struct PlanReport {
    scenario: String,
    turn_radius_m: f64,
    legs: Vec<LegReport>,
    total_length_m: f64,
    seed_rsr_total_length_m: f64,
    /// Posts in lidar view along the path (range, field of view, line of sight).
    lidar_view: ViewShares,
    /// The path's closest approach to a post's surface (`index` from 0: landmark `index + 1`).
    nearest_post: Option<Nearest>,
    /// Its closest approach to a wall (`index` into `sim.walls`).
    nearest_wall: Option<Nearest>,
}

#[derive(Debug, Serialize)]
struct LegReport {
    word: String,
    segments_m: [f64; 3],
    length_m: f64,
    start: PoseReport,
    goal: PoseReport,
    circle_centres: Vec<Point>,
    exit: PoseReport,
    entry: PoseReport,
}

#[derive(Debug, Serialize)]
struct PoseReport {
    x: f64,
    y: f64,
    heading_deg: f64,
}

impl From<Pose> for PoseReport {
    fn from(pose: Pose) -> Self {
        Self {
            x: pose.x,
            y: pose.y,
            heading_deg: pose.heading_deg(),
        }
    }
}

impl LegReport {
    fn new(leg: &DubinsPath) -> Self {
        Self {
            word: leg.word().to_string(),
            segments_m: leg.segments_m(),
            length_m: leg.length_m(),
            start: leg.start().into(),
            goal: leg.goal().into(),
            circle_centres: leg.circle_centres(),
            exit: leg.exit_point().into(),
            entry: leg.entry_point().into(),
        }
    }
}

impl PlanReport {
    fn new(scenario: &Scenario, plan: &MissionPlan, view: &PathView) -> Self {
        Self {
            scenario: scenario.name.clone(),
            turn_radius_m: scenario.planner.turn_radius,
            legs: plan.legs.iter().map(LegReport::new).collect(),
            total_length_m: plan.total_length_m(),
            seed_rsr_total_length_m: plan.seed_rsr_total_length_m(),
            lidar_view: view.shares(),
            nearest_post: view.nearest_post,
            nearest_wall: view.nearest_wall,
        }
    }

    fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "Mission `{}`: {} leg{}, turn radius {} m",
            self.scenario,
            self.legs.len(),
            if self.legs.len() == 1 { "" } else { "s" },
            self.turn_radius_m
        );
        let _ = writeln!(
            out,
            "{:>3}  {:<4} {:>26}  {:<34}  {:<24}  {:<24}  {:>9}",
            "leg",
            "word",
            "segments [m]",
            "circle centres",
            "exit (x, y, deg)",
            "entry (x, y, deg)",
            "length"
        );
        for (i, leg) in self.legs.iter().enumerate() {
            let centres = leg
                .circle_centres
                .iter()
                .map(|c| format!("({:.2}, {:.2})", c.x + 0.0, c.y + 0.0))
                .collect::<Vec<_>>()
                .join(" ");
            let _ = writeln!(
                out,
                "{:>3}  {:<4} {:>8.3} {:>8.3} {:>8.3}  {:<34}  {:<24}  {:<24}  {:>9.3}",
                i + 1,
                leg.word,
                leg.segments_m[0],
                leg.segments_m[1],
                leg.segments_m[2],
                centres,
                fmt_pose(&leg.exit),
                fmt_pose(&leg.entry),
                leg.length_m
            );
        }
        let gain = self.seed_rsr_total_length_m - self.total_length_m;
        let _ = writeln!(out, "total length: {:.3} m", self.total_length_m);
        let saving = if self.seed_rsr_total_length_m > 0.0 {
            format!(", {:.1}%", 100.0 * gain / self.seed_rsr_total_length_m)
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "seed's RSR-only construction: {:.3} m (the full six-word solver saves {:.3} m{saving})",
            self.seed_rsr_total_length_m, gain
        );
        let view = &self.lidar_view;
        let _ = writeln!(
            out,
            "posts in lidar view along the path (every {:.1} m): two or more {:.1}%, one {:.1}%, none {:.1}%; \
             longest stretch with fewer than two: {:.1} m",
            view.step_m,
            100.0 * view.two_or_more,
            100.0 * view.one,
            100.0 * view.none,
            view.longest_below_two_m
        );
        let nearest = |what: &str, name: String, n: &Nearest| {
            format!(
                "{what} {name} at {:.2} m, near ({:.1}, {:.1})",
                n.distance_m, n.at.x, n.at.y
            )
        };
        let post = self
            .nearest_post
            .as_ref()
            .map_or("no posts".to_owned(), |n| {
                nearest("post", format!("L{}", n.index + 1), n)
            });
        let wall = self
            .nearest_wall
            .as_ref()
            .map_or("no walls".to_owned(), |n| {
                nearest("wall", format!("sim.walls[{}]", n.index), n)
            });
        let _ = writeln!(out, "closest approach of the path: {post}; {wall}");
        if let Some(open) = view.mean_without_walls {
            let _ = writeln!(
                out,
                "posts in view on average: {:.2}, {open:.2} with the walls taken away",
                view.mean
            );
        }
        out
    }
}

fn fmt_pose(pose: &PoseReport) -> String {
    format!("({:.2}, {:.2}, {:.1})", pose.x, pose.y, pose.heading_deg)
}
