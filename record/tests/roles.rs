//! Who records what in a multi-process run: the sim's part alone (as with an outside
//! controller that records nothing) holds the plots that depend only on the wire, and the
//! merge shows the outside nodes' plot exactly when a part logs under `/nodes/`.

use std::path::Path;

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use rerun::{RecordingStreamBuilder, Scalars};
use runtime::scenario::Scenario;

/// The sim node's part of the seed mission, recorded as the sim process records it.
fn sim_part(path: &Path, run_id: &str) -> Scenario {
    let scenario = Scenario::seed().expect("seed");
    let target = record::Target {
        file: Some(path.to_path_buf()),
        connect: None,
    };
    let mut sim = record::NodeRecorder::open(faults::Node::Sim, &target, run_id, &scenario)
        .expect("open the sim's part");
    runtime::mission::run_in_process_observed(&scenario, &mut sim).expect("mission");
    sim.close().expect("close");
    scenario
}

/// Every chunk of the file at `path` with rows on a timeline: (store kind is blueprint,
/// entity path, rows). Static chunks (styles) are left out.
fn chunks(path: &Path) -> Vec<(bool, String, usize)> {
    let file = std::io::BufReader::new(std::fs::File::open(path).expect("open"));
    DecoderApp::decode_lazy(file)
        .filter_map(|m| match m.expect("decode") {
            LogMsg::ArrowMsg(store, arrow) => {
                let chunk = Chunk::from_arrow_msg(&arrow).expect("chunk");
                if chunk.is_static() {
                    return None;
                }
                Some((
                    store.kind() == rerun::StoreKind::Blueprint,
                    chunk.entity_path().to_string(),
                    chunk.num_rows(),
                ))
            }
            _ => None,
        })
        .collect()
}

#[test]
fn the_sim_records_the_command_and_lateral_acceleration_whoever_the_controller_is() {
    let dir = tempfile::tempdir().expect("tempdir");
    let part = dir.path().join("sim.rrd");
    sim_part(&part, "run");
    let recorded = chunks(&part);
    let has = |entity: &str| recorded.iter().any(|(bp, e, _)| !bp && e == entity);
    for entity in [
        "/plots/command",
        "/plots/lateral_accel",
        "/plots/cross_track/truth",
    ] {
        assert!(has(entity), "the sim's part has no {entity}");
    }
    // What only the built-in controller knows stays its own.
    assert!(!has("/plots/cross_track/estimate") && !has("/world/controller/carrot"));
}

#[test]
fn the_merge_shows_the_outside_nodes_plot_only_when_a_part_logs_under_nodes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim.rrd");
    sim_part(&sim, "run");
    let controller = dir.path().join("controller.rrd");
    let rec = RecordingStreamBuilder::new("bikeloop")
        .recording_id("run")
        .save(&controller)
        .expect("part");
    rec.set_log_time_enabled(false);
    for k in 0..50 {
        rec.set_time_sequence("tick", k * 4);
        rec.set_duration_secs("sim_time", k as f64 * 0.02);
        rec.log("nodes/controller/heading_error", &Scalars::single(0.1))
            .expect("log");
    }
    rec.flush_blocking().expect("flush");
    drop(rec);

    let view = format!("/view/{}", record::NODES_VIEW);
    let rows_of_view = |merged: &Path| -> usize {
        chunks(merged)
            .iter()
            .filter(|(bp, e, _)| *bp && *e == view)
            .map(|(_, _, rows)| rows)
            .sum()
    };
    let without = dir.path().join("without.rrd");
    record::merge_parts(std::slice::from_ref(&sim), &without).expect("merge");
    // The layout the sim sent: the view, hidden.
    assert_eq!(rows_of_view(&without), 1);
    let with = dir.path().join("with.rrd");
    record::merge_parts(&[sim, controller], &with).expect("merge");
    // ... and the merge's row that shows it.
    assert_eq!(rows_of_view(&with), 2);
}
