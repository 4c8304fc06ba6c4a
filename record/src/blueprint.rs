//! The layouts recordings open with (written by `blueprint_writer.rs`): [`run_layout`] for
//! a closed-loop run and [`replay_layout`] for a replay of a dataset, which has no
//! commands, tyres or faults to show.
//!
//! A run opens on the 2D world framed on the mission (left) beside the plots a reviewer reads
//! first, one above the other and each over the whole run: the x and y errors with their
//! ±3σ, the NIS with its band and μ under the wheels, every one with the fault windows and
//! the estimator's decisions on its zero line. Below: the text logs of every node (yours
//! under `/nodes/` too) and the other plots in tabs. An outside node's scalars
//! (`/nodes/**`) get a plot of their own, hidden until the merge finds some ([`NODES_VIEW`]).

use super::blueprint_writer::{Layout, View, ViewKind};

/// The id of the plot of what outside nodes log under `/nodes/`: hidden in the layout the
/// sim sends, shown by the merge when a part has such entities.
pub const NODES_VIEW: &str = "b1ce1009-0000-4000-8000-00000000c0de";

/// What the main plots of a run include beside their own: the fault windows, the
/// estimator's decisions, the recoveries and the waypoint passages, on the zero line
/// (`marks.rs`).
const MARKS: &str = "+ /plots/marks/**";
/// What the other plots include: the fault windows only.
const BANDS: &str = "+ /plots/marks/fault/**";

/// The layout of a run whose world lies within `bounds` (`[x_min, x_max, y_min, y_max]`).
pub fn run_layout(bounds: [f64; 4]) -> Layout {
    let main = Layout::Vertical(vec![
        (1.0, marked_plot("x error [m] with ±3σ", "/plots/error/x")),
        (1.0, marked_plot("y error [m] with ±3σ", "/plots/error/y")),
        (
            1.0,
            marked_plot("NIS (mean of each scan) and its 95% band", "/plots/nis"),
        ),
        (1.0, banded_plot("μ under the wheels", "/plots/tyres/mu")),
        (
            1.0,
            View::new(ViewKind::Plot, "your nodes", "/nodes")
                .with_contents(["+ /nodes/**", BANDS])
                .hidden_as(NODES_VIEW)
                .into_layout(),
        ),
    ]);
    let more = Layout::Tabs(vec![
        banded_plot("cross-track [m]", "/plots/cross_track"),
        marked_plot("heading error [rad] with ±3σ", "/plots/error/heading"),
        banded_plot("odometry scale with ±3σ", "/plots/odometry_scale"),
        plot("observations so far", "/plots/observations"),
        plot("command (applied)", "/plots/command"),
        plot("lateral acceleration", "/plots/lateral_accel"),
        plot("slip angle", "/plots/tyres/slip_angle"),
        plot("slip ratio", "/plots/tyres/slip_ratio"),
        plot("faults active", "/plots/faults"),
    ]);
    let logs = View::new(ViewKind::Logs, "logs", "/")
        .with_contents(["+ /log/**", "+ /nodes/**"])
        .into_layout();
    Layout::Vertical(vec![
        (
            3.2,
            Layout::Horizontal(vec![
                (
                    1.15,
                    View::new(ViewKind::World, "world", "/world")
                        .with_bounds(bounds)
                        .into_layout(),
                ),
                (1.0, main),
            ]),
        ),
        (1.0, Layout::Horizontal(vec![(1.0, logs), (1.0, more)])),
    ])
}

/// The stretch of a replay's world the layout shows before the time cursor [s].
const REPLAY_RECENT_S: f64 = 120.0;

/// The layout of a replay: the world beside the errors with ±3σ and the NEES, the NIS
/// against its band and the gated observations per landmark, the summary below; with
/// `before` (a tune's recording) a third row with the baseline noise's errors and NEES.
pub fn replay_layout(before: bool) -> Layout {
    let mut rows = vec![
        (
            1.0,
            Layout::Tabs(vec![
                plot("x error [m] with ±3σ", "/plots/error/x"),
                plot("y error [m] with ±3σ", "/plots/error/y"),
                plot("heading error [rad] with ±3σ", "/plots/error/heading"),
                plot("NEES", "/plots/nees"),
            ]),
        ),
        (
            1.0,
            Layout::Tabs(vec![
                // The band is narrow around 2: a spike of the mean would squash it flat.
                View::new(
                    ViewKind::Plot,
                    "NIS (mean of the last 20) and its 95% band",
                    "/plots/nis",
                )
                .with_y_range([0.0, 6.0])
                .into_layout(),
                plot("gated and inflated so far, per landmark", "/plots/gated"),
            ]),
        ),
    ];
    if before {
        rows.push((
            1.0,
            Layout::Tabs(vec![
                plot("before: x error", "/plots/before/error/x"),
                plot("before: y error", "/plots/before/error/y"),
                plot("before: heading error", "/plots/before/error/heading"),
                plot("before: NEES", "/plots/before/nees"),
            ]),
        ));
    }
    let top = Layout::Horizontal(vec![
        (
            3.0,
            View::new(ViewKind::World, "world: the last 2 minutes", "/world")
                .with_recent(REPLAY_RECENT_S)
                .into_layout(),
        ),
        (2.0, Layout::Vertical(rows)),
    ]);
    Layout::Vertical(vec![
        (6.0, top),
        (1.0, View::new(ViewKind::Logs, "logs", "/log").into_layout()),
    ])
}

/// The layout of `bikeloop compare` (`compare.rs`): every run's true and estimated trails and
/// fault marks in one world (the first run's landmarks, path and grid), beside the x and y
/// errors with ±3σ, the NIS and the true cross-track of every run overlaid, each with the
/// runs' fault windows; the runs' logs and more plots below. `runs` are the runs' entity
/// prefixes (`/runs/<label>`).
pub fn compare_layout(runs: &[String]) -> Layout {
    let each = |entities: &[&str]| -> Vec<String> {
        runs.iter()
            .flat_map(|run| entities.iter().map(move |e| format!("+ {run}/{e}")))
            .collect()
    };
    let mut world: Vec<String> = runs
        .first()
        .map(|first| {
            [
                "world/landmarks",
                "world/plan/**",
                "world/grid",
                "world/scale",
                "world/friction",
            ]
            .iter()
            .map(|e| format!("+ {first}/{e}"))
            .collect()
        })
        .unwrap_or_default();
    world.extend(each(&[
        "world/robot/truth/trail",
        "world/robot/truth/position",
        "world/robot/estimate/trail",
        "world/faults/**",
    ]));
    let overlay = |title: &str, entity: &str| {
        View::new(ViewKind::Plot, title, "/")
            .with_contents(each(&[entity, "plots/marks/fault/**"]))
            .into_layout()
    };
    let main = Layout::Vertical(vec![
        (1.0, overlay("x error [m] with ±3σ", "plots/error/x")),
        (1.0, overlay("y error [m] with ±3σ", "plots/error/y")),
        (1.0, overlay("NIS (mean of each scan)", "plots/nis")),
        (
            1.0,
            overlay("true cross-track [m]", "plots/cross_track/truth"),
        ),
    ]);
    let more = Layout::Tabs(vec![
        overlay("heading error [rad] with ±3σ", "plots/error/heading"),
        overlay("μ under the wheels", "plots/tyres/mu"),
        overlay("odometry scale with ±3σ", "plots/odometry_scale"),
    ]);
    let logs = View::new(ViewKind::Logs, "logs", "/")
        .with_contents(each(&["log/**"]))
        .into_layout();
    Layout::Vertical(vec![
        (
            3.2,
            Layout::Horizontal(vec![
                (
                    1.15,
                    View::new(ViewKind::World, "world", "/")
                        .with_contents(world)
                        .into_layout(),
                ),
                (1.0, main),
            ]),
        ),
        (1.0, Layout::Horizontal(vec![(1.0, logs), (1.0, more)])),
    ])
}

/// A plot of everything under `origin`, over the whole run.
fn plot(title: &str, origin: &str) -> Layout {
    View::new(ViewKind::Plot, title, origin).into_layout()
}

/// A plot of everything under `origin`, with the fault windows and decisions ([`MARKS`]).
fn marked_plot(title: &str, origin: &str) -> Layout {
    View::new(ViewKind::Plot, title, origin)
        .with_contents(["+ $origin/**", MARKS])
        .into_layout()
}

/// A plot of everything under `origin`, with the fault windows ([`BANDS`]).
fn banded_plot(title: &str, origin: &str) -> Layout {
    View::new(ViewKind::Plot, title, origin)
        .with_contents(["+ $origin/**", BANDS])
        .into_layout()
}
