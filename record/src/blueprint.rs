//! The layouts recordings open with: [`default_blueprint`] for a closed-loop run (the 2D
//! world large on the left, the plots in tabs on the right, the nodes' text logs below;
//! sent once, by the primary stream) and [`replay_blueprint`] for a replay of a dataset,
//! which has no commands, tyres or faults to show.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial2DView, Tabs,
    TextLogView, TimePanel, TimeSeriesView, Vertical,
};

/// The estimation error plots both layouts open with.
const ERRORS: [(&str, &str); 3] = [
    ("x error", "/plots/error/x"),
    ("y error", "/plots/error/y"),
    ("heading error", "/plots/error/heading"),
];

/// The layout every recording of a run opens with: three rows of plot tabs.
pub fn default_blueprint() -> Blueprint {
    framed([
        plot_tabs(
            ERRORS
                .iter()
                .chain(&[("NIS", "/plots/nis"), ("faults", "/plots/faults")]),
        ),
        plot_tabs(&[
            ("command", "/plots/command"),
            ("lateral acceleration", "/plots/lateral_accel"),
            ("cross-track", "/plots/cross_track"),
        ]),
        plot_tabs(&[
            ("slip angle", "/plots/tyres/slip_angle"),
            ("slip ratio", "/plots/tyres/slip_ratio"),
            ("μ under the wheels", "/plots/tyres/mu"),
        ]),
    ])
}

/// The layout of a replay: the world beside the errors with ±3σ and the NEES, the NIS
/// against its band and the gated observations per landmark, the summary below; with
/// `before` (a tune's recording) a third row with the baseline noise's errors and NEES.
pub fn replay_blueprint(before: bool) -> Blueprint {
    let mut rows = vec![
        plot_tabs(ERRORS.iter().chain(&[("NEES", "/plots/nees")])),
        plot_tabs(&[
            ("NIS", "/plots/nis"),
            ("gated per landmark", "/plots/gated"),
        ]),
    ];
    if before {
        rows.push(plot_tabs(&[
            ("before: x error", "/plots/before/error/x"),
            ("before: y error", "/plots/before/error/y"),
            ("before: heading error", "/plots/before/error/heading"),
            ("before: NEES", "/plots/before/nees"),
        ]));
    }
    framed(rows)
}

/// One tab of a time-series view per (title, entity).
fn plot_tabs<'a>(plots: impl IntoIterator<Item = &'a (&'a str, &'a str)>) -> ContainerLike {
    Tabs::new(
        plots
            .into_iter()
            .map(|(title, origin)| TimeSeriesView::new(*title).with_origin(*origin).into()),
    )
    .into()
}

/// The world left of the rows of `plots`, the text logs below, the side panels collapsed.
fn framed(plots: impl IntoIterator<Item = ContainerLike>) -> Blueprint {
    let plots = Vertical::new(plots);
    let top = Horizontal::new([
        Spatial2DView::new("world").with_origin("/world").into(),
        plots.into(),
    ])
    .with_column_shares([3.0, 2.0]);
    let root = Vertical::new([
        top.into(),
        TextLogView::new("logs").with_origin("/log").into(),
    ])
    .with_row_shares([4.0, 1.0]);
    // Following: a file opens with the cursor at the end of the run.
    Blueprint::new(root)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_state(PanelState::Collapsed)
                .with_timeline(super::columns::SIM_TIME)
                .with_play_state(rerun::blueprint::components::PlayState::Following),
        )
}
