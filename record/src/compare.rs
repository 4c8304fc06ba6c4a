//! [`compare_runs`]: two or more runs' recordings in one, for `bikeloop compare`.
//!
//! Each run's data moves under a prefix of its own, `/runs/<label>/...` (the entity paths of
//! two runs collide otherwise, and their series would merge), on the runs' own timelines:
//! the runs are aligned by sim time. Their layouts and properties are left out; the compare
//! recording has its own layout ([`super::blueprint::compare_layout`]: the true and
//! estimated trails of every run in one world, the x and y errors with ±3σ, the NIS and the
//! true cross-track of every run overlaid over the whole run, with each run's fault windows)
//! and its own name. Each run is drawn in a colour of its own, and its series are named
//! after it.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use anyhow::Context;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, ChunkId, LogMsg};
use rerun::{Color, LineStrips2D, Points2D, RecordingStream, SeriesLines, SeriesPoints, StoreKind};

use super::columns::SIM_TIME;
use super::world::faded;

/// The colour of the k-th run, in turn.
const RUN_COLOURS: [[u8; 4]; 6] = [
    [70, 150, 255, 255],
    [255, 140, 40, 255],
    [70, 200, 100, 255],
    [220, 90, 220, 255],
    [235, 215, 70, 255],
    [170, 170, 170, 255],
];

/// One run to compare: its label (the prefix) and its recording.
#[derive(Debug, Clone)]
pub struct ComparedRun {
    /// `/runs/<label>/` holds its data: letters, digits, `-` and `_`.
    pub label: String,
    /// Its `recording.rrd`.
    pub recording: PathBuf,
}

/// What went into a compare recording.
#[derive(Debug, Clone, Default)]
pub struct CompareReport {
    /// Chunks moved under the runs' prefixes.
    pub chunks: usize,
    /// The fault windows found, as (label, fault entity name).
    pub fault_windows: Vec<(String, String)>,
}

/// The prefix of run `label`'s data.
pub fn prefix(label: &str) -> String {
    format!("runs/{label}")
}

/// Writes `runs` into one recording at `out` (whole or not at all).
pub fn compare_runs(runs: &[ComparedRun], out: &Path) -> anyhow::Result<CompareReport> {
    let labels: Vec<String> = runs.iter().map(|r| r.label.clone()).collect();
    let target = super::Target {
        file: Some(out.to_path_buf()),
        connect: None,
    };
    let rec = super::open(
        &target,
        &format!("bikeloop-compare-{}", labels.join("-")),
        super::Role::Part,
    )?;
    rec.send_recording_name(format!("bikeloop compare: {}", labels.join(" vs ")))?;
    let prefixes: Vec<String> = labels.iter().map(|l| format!("/{}", prefix(l))).collect();
    super::blueprint_writer::send(&rec, &super::blueprint::compare_layout(&prefixes), SIM_TIME)?;
    let mut report = CompareReport::default();
    for (k, run) in runs.iter().enumerate() {
        let colour = RUN_COLOURS[k % RUN_COLOURS.len()];
        let chunks = read_chunks(&run.recording)?;
        for chunk in chunks {
            let path = chunk.entity_path().to_string();
            if path.starts_with("/__properties") {
                continue;
            }
            if let Some(fault) = path.strip_prefix("/plots/marks/fault/")
                && chunk.is_static()
            {
                report
                    .fault_windows
                    .push((run.label.clone(), fault.to_owned()));
                let points = chunk
                    .components()
                    .keys()
                    .any(|d| d.to_string().contains("SeriesPoints"));
                restyle_fault(&rec, &run.label, &path, fault, colour, points)?;
            }
            let moved = Chunk::new(
                ChunkId::new(),
                format!("{}{path}", prefix(&run.label)).into(),
                Some(chunk.is_row_ids_sorted()),
                chunk.row_ids_array().clone(),
                chunk.timelines().clone(),
                chunk.components().clone(),
            )
            .with_context(|| format!("cannot move {path} of {}", run.recording.display()))?;
            rec.send_chunk(moved);
            report.chunks += 1;
        }
        restyle(&rec, &run.label, colour)?;
    }
    super::close(rec)?;
    Ok(report)
}

/// The recording store's chunks of the file at `path`.
fn read_chunks(path: &Path) -> anyhow::Result<Vec<Chunk>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut chunks = Vec::new();
    for message in DecoderApp::decode_lazy(BufReader::new(file)) {
        let message = message.with_context(|| format!("cannot read {}", path.display()))?;
        if let LogMsg::ArrowMsg(store, arrow) = message
            && store.kind() == StoreKind::Recording
        {
            chunks.push(
                Chunk::from_arrow_msg(&arrow)
                    .with_context(|| format!("a malformed chunk in {}", path.display()))?,
            );
        }
    }
    Ok(chunks)
}

/// Run `label`'s series named after it and drawn in its colour (static, after its own
/// styles: the later row wins).
fn restyle(rec: &RecordingStream, label: &str, colour: [u8; 4]) -> anyhow::Result<()> {
    let at = |entity: &str| format!("{}/{entity}", prefix(label));
    let [r, g, b, _] = colour;
    let line = Color::from_rgb(r, g, b);
    let faint = faded(colour, 110);
    for (entity, names) in [
        ("plots/error/x", ["x error", "+3σ", "-3σ"]),
        ("plots/error/y", ["y error", "+3σ", "-3σ"]),
        ("plots/error/heading", ["heading error", "+3σ", "-3σ"]),
        ("plots/nis", ["NIS", "band low", "band high"]),
        ("plots/odometry_scale", ["odometry scale", "+3σ", "-3σ"]),
    ] {
        rec.log_static(
            at(entity),
            &SeriesLines::new()
                .with_names(names.map(|n| format!("{label}: {n}")))
                .with_colors([line, faint, faint]),
        )?;
    }
    rec.log_static(
        at("plots/cross_track/truth"),
        &SeriesLines::new()
            .with_names([format!("{label}: true cross-track")])
            .with_colors([line]),
    )?;
    rec.log_static(
        at("plots/tyres/mu"),
        &SeriesLines::new()
            .with_names([format!("{label}: μ front"), format!("{label}: μ rear")])
            .with_colors([line, faint]),
    )?;
    rec.log_static(
        at("world/robot/truth/trail"),
        &LineStrips2D::update_fields()
            .with_colors([line])
            .with_radii([0.3]),
    )?;
    rec.log_static(
        at("world/robot/estimate/trail"),
        &LineStrips2D::update_fields()
            .with_colors([faded(colour, 170)])
            .with_radii([0.12]),
    )?;
    rec.log_static(
        at("world/robot/truth/position"),
        &Points2D::update_fields()
            .with_colors([line])
            .with_labels([label]),
    )?;
    Ok(())
}

/// A fault window of run `label` in its colour, named after the run.
fn restyle_fault(
    rec: &RecordingStream,
    label: &str,
    path: &str,
    fault: &str,
    colour: [u8; 4],
    points: bool,
) -> anyhow::Result<()> {
    let entity = format!("{}{path}", prefix(label));
    let name = format!("{label}: fault {fault}");
    if points {
        rec.log_static(
            entity,
            &SeriesPoints::new()
                .with_names([name])
                .with_colors([faded(colour, 255)])
                .with_marker_sizes([9.0]),
        )?;
    } else {
        rec.log_static(
            entity,
            &SeriesLines::new()
                .with_names([name])
                .with_colors([faded(colour, 110)])
                .with_widths([14.0]),
        )?;
    }
    Ok(())
}
