//! The default layout: the 2D world large on the left, the plots in tabs of two on the
//! right, the nodes' text logs below. Sent once, by the primary stream.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView, Tabs, TextLogView,
    TimePanel, TimeSeriesView, Vertical,
};

/// The layout every recording opens with.
pub fn default_blueprint() -> Blueprint {
    let plots = Vertical::new([
        Tabs::new([
            TimeSeriesView::new("x error")
                .with_origin("/plots/error/x")
                .into(),
            TimeSeriesView::new("y error")
                .with_origin("/plots/error/y")
                .into(),
            TimeSeriesView::new("heading error")
                .with_origin("/plots/error/heading")
                .into(),
            TimeSeriesView::new("NIS").with_origin("/plots/nis").into(),
            TimeSeriesView::new("faults")
                .with_origin("/plots/faults")
                .into(),
        ])
        .into(),
        Tabs::new([
            TimeSeriesView::new("command")
                .with_origin("/plots/command")
                .into(),
            TimeSeriesView::new("lateral acceleration")
                .with_origin("/plots/lateral_accel")
                .into(),
            TimeSeriesView::new("cross-track")
                .with_origin("/plots/cross_track")
                .into(),
        ])
        .into(),
        Tabs::new([
            TimeSeriesView::new("slip angle")
                .with_origin("/plots/tyres/slip_angle")
                .into(),
            TimeSeriesView::new("slip ratio")
                .with_origin("/plots/tyres/slip_ratio")
                .into(),
            TimeSeriesView::new("μ under the wheels")
                .with_origin("/plots/tyres/mu")
                .into(),
        ])
        .into(),
    ]);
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
