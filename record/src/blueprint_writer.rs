//! Writes a [`Layout`] as the messages of a Rerun blueprint store (the layout a recording
//! opens with), with the view properties the SDK's blueprint builder has no setter for:
//! every plot's time axis spans the whole run (from the first to the last row, whatever the
//! time cursor), its legend sits top right (over the end of a run, mostly quiet), and the 2D world opens framed on given bounds.
//!
//! The containers and views are the blueprint archetypes the viewer reads
//! (`ContainerBlueprint`, `ViewBlueprint`, `ViewContents`, the view properties under
//! `view/<id>/<archetype>`), logged to an in-memory blueprint stream. Their ids are
//! numbered, so one layout gives the same messages every time (save for row ids).

use anyhow::Context;
use rerun::external::re_log_types::{BlueprintActivationCommand, StoreId};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, PanelBlueprint, PlotLegend, ScalarAxis, TimeAxis, TimePanelBlueprint,
    ViewBlueprint, ViewContents, ViewportBlueprint, VisibleTimeRanges, VisualBounds2D,
};
use rerun::external::re_sdk_types::blueprint::components::{
    ActiveTab, ColumnShare, ContainerKind, Corner2D, IncludedContent, LinkAxis, PanelState,
    PlayState, QueryExpression, RootContainer, RowShare, TimelineName, ViewClass, VisibleTimeRange,
};
use rerun::external::re_sdk_types::datatypes::{
    Range1D, Range2D, TimeInt, TimeRange, TimeRangeBoundary, Uuid, VisibleTimeRange as RecentRange,
};
use rerun::log::LogMsg;
use rerun::{RecordingStream, RecordingStreamBuilder};

/// A layout: containers of views.
#[derive(Debug, Clone)]
pub enum Layout {
    /// Side by side, each with its share of the width.
    Horizontal(Vec<(f32, Layout)>),
    /// One above the other, each with its share of the height.
    Vertical(Vec<(f32, Layout)>),
    /// Tabs, the first one active.
    Tabs(Vec<Layout>),
    /// One view.
    View(View),
}

/// What a view shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewKind {
    /// The 2D world.
    World,
    /// Time series over the whole run.
    Plot,
    /// Text logs.
    Logs,
}

/// One view: its kind, title, origin and the entities it includes.
#[derive(Debug, Clone)]
pub struct View {
    kind: ViewKind,
    title: String,
    origin: String,
    contents: Vec<String>,
    bounds: Option<[f64; 4]>,
    /// A fixed id instead of a numbered one, for a view changed after the fact.
    id: Option<&'static str>,
    visible: bool,
    /// A plot's y axis opens on this range (instead of fitting all the data).
    y_range: Option<[f64; 2]>,
    /// A 2D view shows what was logged over this many seconds before the cursor (instead of
    /// the latest value of each entity only).
    recent_s: Option<f64>,
}

impl View {
    /// A view of `kind` titled `title`, showing everything under `origin`.
    pub fn new(kind: ViewKind, title: impl Into<String>, origin: impl Into<String>) -> Self {
        Self {
            kind,
            title: title.into(),
            origin: origin.into(),
            contents: vec!["+ $origin/**".to_owned()],
            bounds: None,
            id: None,
            visible: true,
            y_range: None,
            recent_s: None,
        }
    }

    /// Opens a plot's y axis on `[min, max]` (the user can still zoom out).
    pub fn with_y_range(mut self, range: [f64; 2]) -> Self {
        self.y_range = Some(range);
        self
    }

    /// Shows a 2D view's entities over the last `seconds` of sim time before the cursor.
    pub fn with_recent(mut self, seconds: f64) -> Self {
        self.recent_s = Some(seconds);
        self
    }

    /// Gives the view the id `id` (a UUID string) and hides it until [`show_view`] shows it.
    pub fn hidden_as(mut self, id: &'static str) -> Self {
        self.id = Some(id);
        self.visible = false;
        self
    }

    /// Shows these entities instead (query expressions: `+ /plots/error/x`, `+ /nodes/**`).
    pub fn with_contents(mut self, contents: impl IntoIterator<Item = impl Into<String>>) -> Self {
        self.contents = contents.into_iter().map(Into::into).collect();
        self
    }

    /// Opens framed on `[x_min, x_max, y_min, y_max]` (a 2D view).
    pub fn with_bounds(mut self, bounds: [f64; 4]) -> Self {
        self.bounds = Some(bounds);
        self
    }

    /// The view as a layout of its own.
    pub fn into_layout(self) -> Layout {
        Layout::View(self)
    }
}

/// The messages of a blueprint store holding `layout`, then the command that activates it
/// (as default and at once). The time panel starts collapsed on `timeline`, with the
/// cursor at the end of the data (following it while a live run records).
pub fn blueprint_messages(
    application_id: &'static str,
    layout: &Layout,
    timeline: &str,
) -> anyhow::Result<(Vec<LogMsg>, BlueprintActivationCommand)> {
    let (stream, storage) = RecordingStreamBuilder::new(application_id)
        .blueprint()
        .memory()
        .context("cannot start the layout")?;
    stream.set_time_sequence("blueprint", 0);
    let mut ids = 0_u64;
    let root = write(&stream, layout, timeline, &mut ids)?;
    let Some(root) = root.strip_prefix("container/") else {
        anyhow::bail!("a layout's root must be a container (internal)");
    };
    stream.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer(uuid_of(root)?))
            .with_auto_layout(false)
            .with_auto_views(false),
    )?;
    for panel in ["blueprint_panel", "selection_panel"] {
        stream.log(
            panel,
            &PanelBlueprint::new().with_state(PanelState::Collapsed),
        )?;
    }
    stream.log(
        "time_panel",
        &TimePanelBlueprint::new()
            .with_state(PanelState::Collapsed)
            .with_timeline(TimelineName::from(timeline))
            .with_play_state(PlayState::Following),
    )?;
    let messages = storage.take();
    let Some(store) = messages.first().map(|m| m.store_id().clone()) else {
        anyhow::bail!("the layout wrote no messages (internal)");
    };
    Ok((
        messages,
        BlueprintActivationCommand {
            blueprint_id: store,
            make_active: true,
            make_default: true,
        },
    ))
}

/// Sends `layout` over `rec` (the primary stream of a run, or a replay's).
pub fn send(rec: &RecordingStream, layout: &Layout, timeline: &str) -> anyhow::Result<()> {
    let (messages, activation) = blueprint_messages(super::APPLICATION_ID, layout, timeline)?;
    rec.send_blueprint(messages, activation);
    Ok(())
}

/// The messages that show the view hidden as `id` ([`View::hidden_as`]) in the layout of the
/// blueprint store `store`, to go before that store's activation command.
pub fn show_view(store: &StoreId, id: &str) -> anyhow::Result<Vec<LogMsg>> {
    let (stream, storage) = RecordingStreamBuilder::new(store.application_id().clone())
        .recording_id(store.recording_id().clone())
        .blueprint()
        .memory()
        .context("cannot change the layout")?;
    stream.set_time_sequence("blueprint", 0);
    stream.log(
        format!("view/{id}"),
        &ViewBlueprint::update_fields().with_visible(true),
    )?;
    Ok(storage
        .take()
        .into_iter()
        .filter(|m| !matches!(m, LogMsg::SetStoreInfo(_)))
        .collect())
}

/// Logs `layout` and everything in it; returns its blueprint path.
fn write(
    stream: &RecordingStream,
    layout: &Layout,
    timeline: &str,
    ids: &mut u64,
) -> anyhow::Result<String> {
    let (kind, children, shares): (ContainerKind, Vec<&Layout>, Vec<f32>) = match layout {
        Layout::View(view) => return write_view(stream, view, timeline, ids),
        Layout::Horizontal(parts) => (
            ContainerKind::Horizontal,
            parts.iter().map(|(_, l)| l).collect(),
            parts.iter().map(|(s, _)| *s).collect(),
        ),
        Layout::Vertical(parts) => (
            ContainerKind::Vertical,
            parts.iter().map(|(_, l)| l).collect(),
            parts.iter().map(|(s, _)| *s).collect(),
        ),
        Layout::Tabs(parts) => (ContainerKind::Tabs, parts.iter().collect(), Vec::new()),
    };
    let path = format!("container/{}", next_id(ids));
    let mut paths = Vec::new();
    for child in children {
        paths.push(write(stream, child, timeline, ids)?);
    }
    let mut container = ContainerBlueprint::new(kind)
        .with_contents(paths.iter().map(|p| IncludedContent(p.as_str().into())));
    match kind {
        ContainerKind::Horizontal => {
            container = container.with_col_shares(shares.into_iter().map(ColumnShare::from));
        }
        ContainerKind::Vertical => {
            container = container.with_row_shares(shares.into_iter().map(RowShare::from));
        }
        _ => {
            if let Some(first) = paths.first() {
                container = container.with_active_tab(ActiveTab(first.as_str().into()));
            }
        }
    }
    stream.log(path.as_str(), &container)?;
    Ok(path)
}

/// Logs one view with its contents and properties; returns its blueprint path.
fn write_view(
    stream: &RecordingStream,
    view: &View,
    timeline: &str,
    ids: &mut u64,
) -> anyhow::Result<String> {
    let path = match view.id {
        Some(id) => format!("view/{id}"),
        None => format!("view/{}", next_id(ids)),
    };
    let class = match view.kind {
        ViewKind::World => "2D",
        ViewKind::Plot => "TimeSeries",
        ViewKind::Logs => "TextLog",
    };
    stream.log(
        format!("{path}/ViewContents"),
        &ViewContents::new(
            view.contents
                .iter()
                .map(|q| QueryExpression(q.as_str().into())),
        ),
    )?;
    stream.log(
        path.as_str(),
        &ViewBlueprint::new(ViewClass(class.into()))
            .with_display_name(view.title.as_str())
            .with_space_origin(view.origin.as_str())
            .with_visible(view.visible),
    )?;
    if view.kind == ViewKind::Plot {
        let whole_run = TimeRange {
            start: TimeRangeBoundary::Infinite,
            end: TimeRangeBoundary::Infinite,
        };
        stream.log(
            format!("{path}/TimeAxis"),
            &TimeAxis::update_fields()
                .with_link(LinkAxis::Independent)
                .with_view_range(whole_run),
        )?;
        stream.log(
            format!("{path}/PlotLegend"),
            &PlotLegend::update_fields()
                .with_corner(Corner2D::RightTop)
                .with_visible(true),
        )?;
    }
    if let Some(range) = view.y_range {
        stream.log(
            format!("{path}/ScalarAxis"),
            &ScalarAxis::update_fields().with_range(Range1D(range)),
        )?;
    }
    if let Some(seconds) = view.recent_s {
        let nanos = (seconds * 1e9).round() as i64;
        stream.log(
            format!("{path}/VisibleTimeRanges"),
            &VisibleTimeRanges::new([VisibleTimeRange(RecentRange {
                timeline: timeline.into(),
                range: TimeRange {
                    start: TimeRangeBoundary::CursorRelative(TimeInt(-nanos)),
                    end: TimeRangeBoundary::CursorRelative(TimeInt(0)),
                },
            })]),
        )?;
    }
    if let Some([x_min, x_max, y_min, y_max]) = view.bounds {
        stream.log(
            format!("{path}/VisualBounds2D"),
            &VisualBounds2D::new(Range2D {
                x_range: Range1D([x_min, x_max]),
                y_range: Range1D([y_min, y_max]),
            }),
        )?;
    }
    Ok(path)
}

/// The next numbered id, as a UUID string (version 4 layout, so the viewer parses it).
fn next_id(ids: &mut u64) -> String {
    *ids += 1;
    format!("b1ce1009-0000-4000-8000-{:012x}", *ids)
}

/// The UUID datatype of an id made by [`next_id`].
fn uuid_of(id: &str) -> anyhow::Result<Uuid> {
    let hex: String = id.chars().filter(|c| *c != '-').collect();
    let mut bytes = [0_u8; 16];
    for (k, byte) in bytes.iter_mut().enumerate() {
        *byte = u8::from_str_radix(hex.get(2 * k..2 * k + 2).unwrap_or("zz"), 16)
            .with_context(|| format!("{id} is not a UUID (internal)"))?;
    }
    Ok(Uuid { bytes })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_uuids_whose_bytes_round_trip() {
        let mut ids = 0;
        let id = next_id(&mut ids);
        assert_eq!(id, "b1ce1009-0000-4000-8000-000000000001");
        let uuid = uuid_of(&id).expect("uuid");
        assert_eq!(uuid.bytes[0], 0xb1);
        assert_eq!(uuid.bytes[15], 0x01);
        assert!(uuid_of("not-a-uuid").is_err());
    }
}
