//! Merging the part files of a multi-process run into one `recording.rrd`.
//!
//! Every node of a multi-process run writes its own part into the run's `parts/` folder
//! (same application id, the run id as recording id), the built-in nodes and outside ones
//! alike ([`list_parts`] finds them all). [`merge_parts`] reads each part's messages and
//! writes them all into one file, with one store-info message per store and a fresh footer,
//! so `rerun recording.rrd` opens one recording and `rerun rrd verify` passes.
//!
//! A part cut short (its node was killed) contributes what it holds up to the cut. A part
//! that cannot be merged is left out whole, with the reason, and the merge goes on: a file
//! that is not a Rerun recording, another application or recording id, or a timeline whose
//! type differs from the run's (`tick` is a sequence, `sim_time` a duration: one timeline
//! with two types breaks the footer of the merged file, and with it the whole recording).
//! The merged file is written whole or not at all (`whole_file.rs`).

use std::collections::{BTreeMap, HashSet};
use std::io::BufReader;
use std::path::{Path, PathBuf};

use anyhow::Context;
use rerun::external::re_log_encoding::{DecoderApp, Encoder};
use rerun::log::{Chunk, LogMsg};
use rerun::time::TimeType;
use rerun::{StoreKind, external::re_log_types::StoreId};

use super::columns::{SIM_TIME, TICK};

/// Where outside nodes log their own entities.
const NODES: &str = "nodes";
use super::whole_file::write_whole;

/// What a merge did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MergeReport {
    /// Messages written.
    pub messages: usize,
    /// Parts that ended early (no footer, or a cut message), with the reason; what they held
    /// up to there is merged.
    pub truncated: Vec<(PathBuf, String)>,
    /// Parts that did not exist (a node that never started recording).
    pub missing: Vec<PathBuf>,
    /// Parts left out whole, with the reason.
    pub skipped: Vec<(PathBuf, String)>,
    /// Parts merged with a remark (a layout of their own left out, an extra timeline).
    pub notes: Vec<(PathBuf, String)>,
}

impl MergeReport {
    /// One warning line per part that was not merged as it is, for the launcher to print. A
    /// missing part is no warning: a node of your own that logs nothing writes none.
    pub fn warnings(&self, out: &Path) -> Vec<String> {
        let out = out.display();
        let mut lines = Vec::new();
        for (part, why) in &self.skipped {
            lines.push(format!(
                "the recording part {} is left out of {out}: {why}",
                part.display()
            ));
        }
        for (part, why) in &self.truncated {
            lines.push(format!(
                "the recording part {} ends early ({why}); {out} keeps what it holds",
                part.display()
            ));
        }
        for (part, what) in &self.notes {
            lines.push(format!("the recording part {}: {what}", part.display()));
        }
        lines
    }
}

/// Every part file in a run's `parts/` folder (`*.rrd`, partial ones included: a node that
/// was killed leaves its part as it was): `sim.rrd` first (it holds the run's layout),
/// then by name. No folder: no parts.
pub fn list_parts(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(err) if err.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(err) => return Err(err).with_context(|| format!("cannot list {}", dir.display())),
    };
    let mut parts = Vec::new();
    for entry in entries {
        let path = entry
            .with_context(|| format!("cannot list {}", dir.display()))?
            .path();
        if path.is_file() && path.extension().is_some_and(|e| e == "rrd") {
            parts.push(path);
        }
    }
    parts.sort_by_key(|p| (p.file_stem().is_none_or(|s| s != "sim"), p.clone()));
    Ok(parts)
}

/// Merges `parts` (in order) into `out`, leaving out those that cannot be merged (see the
/// module doc). An error only when `out` cannot be written (then nothing is left under its
/// name).
pub fn merge_parts(parts: &[PathBuf], out: &Path) -> anyhow::Result<MergeReport> {
    let mut report = MergeReport::default();
    let mut contract = Contract::new();
    let mut merged: Vec<(&PathBuf, Vec<LogMsg>)> = Vec::new();
    for path in parts {
        match read_part(path, &contract) {
            Read::Missing => report.missing.push(path.clone()),
            Read::Refused(why) => report.skipped.push((path.clone(), why)),
            Read::Part(part) => {
                if let Some(why) = part.cut {
                    report.truncated.push((path.clone(), why));
                }
                report
                    .notes
                    .extend(part.notes.into_iter().map(|n| (path.clone(), n)));
                contract = part.contract;
                merged.push((path, part.messages));
            }
        }
    }
    if contract.nodes
        && let Some(layout) = &contract.blueprint
    {
        show_nodes_view(&mut merged, layout)?;
    }
    // The checks above cover what is known to break a merged file; should the encoder still
    // refuse the whole, the parts are added one at a time and those it refuses left out.
    let bytes = match encode(merged.iter().flat_map(|(_, m)| m)) {
        Ok(bytes) => bytes,
        Err(_) => {
            let mut kept: Vec<(&PathBuf, Vec<LogMsg>)> = Vec::new();
            for (path, messages) in merged {
                kept.push((path, messages));
                if let Err(err) = encode(kept.iter().flat_map(|(_, m)| m)) {
                    kept.pop();
                    report
                        .skipped
                        .push((path.clone(), format!("it breaks the merged file ({err:#})")));
                }
            }
            merged = kept;
            encode(merged.iter().flat_map(|(_, m)| m)).context("encoding the merged recording")?
        }
    };
    report.messages = merged.iter().map(|(_, m)| m.len()).sum();
    write_whole(out, &bytes)?;
    Ok(report)
}

/// Shows the plot of the outside nodes' entities in the run's layout (the blueprint store
/// `layout`): the change goes just before the layout's activation.
fn show_nodes_view(merged: &mut [(&PathBuf, Vec<LogMsg>)], layout: &StoreId) -> anyhow::Result<()> {
    let show = super::blueprint_writer::show_view(layout, super::blueprint::NODES_VIEW)?;
    for (_, messages) in merged.iter_mut() {
        let activation = messages.iter().position(
            |m| matches!(m, LogMsg::BlueprintActivationCommand(c) if c.blueprint_id == *layout),
        );
        if let Some(at) = activation {
            messages.splice(at..at, show);
            return Ok(());
        }
    }
    if let Some((_, last)) = merged.last_mut() {
        last.extend(show);
    }
    Ok(())
}

/// `messages` as one `.rrd` file with its footer, in memory.
fn encode<'a>(messages: impl IntoIterator<Item = &'a LogMsg>) -> anyhow::Result<Vec<u8>> {
    let mut encoder = Encoder::local()?;
    for message in messages {
        encoder.append(message)?;
    }
    encoder.finish()?;
    Ok(encoder.into_inner()?)
}

/// What every part must agree on, from the parts merged so far.
#[derive(Debug, Clone)]
struct Contract {
    /// The run's recording store (from the first part that has one).
    recording: Option<StoreId>,
    /// Stores announced so far (their store info is written once).
    announced: HashSet<StoreId>,
    /// The layout's store (from the first part that has one; others' layouts are left out).
    blueprint: Option<StoreId>,
    /// Each timeline's type.
    timelines: BTreeMap<String, TimeType>,
    /// A part logs outside nodes' entities (under `/nodes/`): the layout shows their plot.
    nodes: bool,
}

impl Contract {
    /// The run's timelines: `tick` a sequence, `sim_time` a duration.
    fn new() -> Self {
        Self {
            recording: None,
            announced: HashSet::new(),
            blueprint: None,
            timelines: BTreeMap::from([
                (TICK.to_owned(), TimeType::Sequence),
                (SIM_TIME.to_owned(), TimeType::DurationNs),
            ]),
            nodes: false,
        }
    }
}

/// One part, read.
enum Read {
    Missing,
    Refused(String),
    Part(Part),
}

/// A part that can be merged.
struct Part {
    /// Its messages, without those left out (another layout, repeated store infos).
    messages: Vec<LogMsg>,
    /// The contract with this part merged.
    contract: Contract,
    /// Why it ends early, when it does.
    cut: Option<String>,
    /// Remarks for the report.
    notes: Vec<String>,
}

/// Reads the part at `path` against what the parts before it set.
fn read_part(path: &Path, contract: &Contract) -> Read {
    let file = match std::fs::File::open(path) {
        Ok(file) => file,
        Err(err) if err.kind() == std::io::ErrorKind::NotFound => return Read::Missing,
        Err(err) => return Read::Refused(format!("it cannot be read ({err})")),
    };
    let mut part = Part {
        messages: Vec::new(),
        contract: contract.clone(),
        cut: None,
        notes: Vec::new(),
    };
    let mut read_any = false;
    let mut other_layout = false;
    let mut decoder = DecoderApp::decode_lazy(BufReader::new(file));
    for message in decoder.by_ref() {
        let message = match message {
            Ok(message) => message,
            Err(err) if !read_any => {
                return Read::Refused(format!("it is not a Rerun recording ({err})"));
            }
            Err(err) => {
                part.cut = Some(err.to_string());
                break;
            }
        };
        read_any = true;
        let store = message.store_id().clone();
        if store.kind() == StoreKind::Blueprint {
            if *store.application_id().as_str() != *super::APPLICATION_ID {
                other_layout = true;
                continue;
            }
            match &part.contract.blueprint {
                Some(kept) if *kept != store => {
                    other_layout = true;
                    continue;
                }
                Some(_) => {}
                None => part.contract.blueprint = Some(store.clone()),
            }
        } else if let Err(why) = check_recording(&mut part.contract, &store, &message) {
            return Read::Refused(why);
        }
        if matches!(message, LogMsg::SetStoreInfo(_)) && !part.contract.announced.insert(store) {
            continue;
        }
        part.messages.push(message);
    }
    if !read_any {
        return Read::Refused("it holds no data".to_owned());
    }
    // A cut in the last message reads as the end of the stream: the footer tells.
    if part.cut.is_none() && decoder.rrd_manifests().is_ok_and(|m| m.is_empty()) {
        part.cut = Some("it has no footer: its node did not finish it".to_owned());
    }
    if other_layout {
        part.notes
            .push("its own layout is left out (the run's layout comes from the sim)".to_owned());
    }
    let extra: Vec<&str> = part
        .contract
        .timelines
        .keys()
        .filter(|name| !contract.timelines.contains_key(*name))
        .map(String::as_str)
        .collect();
    if !extra.is_empty() {
        part.notes.push(format!(
            "it adds the timeline(s) {} beside the run's `{TICK}` and `{SIM_TIME}`",
            extra.join(", ")
        ));
    }
    Read::Part(part)
}

/// Checks one message of a recording store against the run: the application and recording
/// id, and the type of every timeline its chunk is on.
fn check_recording(
    contract: &mut Contract,
    store: &StoreId,
    message: &LogMsg,
) -> Result<(), String> {
    let app = store.application_id().as_str();
    if app != super::APPLICATION_ID {
        return Err(format!(
            "its application id is `{app}`, the run's is `{}`",
            super::APPLICATION_ID
        ));
    }
    match &contract.recording {
        Some(run) if run != store => {
            return Err(format!(
                "its recording id is `{}`, the run's is `{}`",
                store.recording_id(),
                run.recording_id()
            ));
        }
        Some(_) => {}
        None => contract.recording = Some(store.clone()),
    }
    let LogMsg::ArrowMsg(_, arrow) = message else {
        return Ok(());
    };
    let chunk =
        Chunk::from_arrow_msg(arrow).map_err(|err| format!("a chunk is malformed ({err})"))?;
    contract.nodes |= chunk.entity_path().starts_with(&NODES.into());
    for (name, column) in chunk.timelines() {
        let typ = column.timeline().typ();
        match contract.timelines.get(name.as_str()) {
            Some(expected) if *expected != typ => {
                return Err(format!(
                    "on {} its timeline `{name}` is a {}, the run's is a {} ({})",
                    chunk.entity_path(),
                    type_name(typ),
                    type_name(*expected),
                    how_to_log(name.as_str())
                ));
            }
            Some(_) => {}
            None => {
                contract.timelines.insert(name.as_str().to_owned(), typ);
            }
        }
    }
    Ok(())
}

/// A timeline type as the SDKs name it.
fn type_name(typ: TimeType) -> &'static str {
    match typ {
        TimeType::Sequence => "sequence",
        TimeType::DurationNs => "duration",
        TimeType::TimestampNs => "timestamp",
    }
}

/// How a node logs the run's own timelines right (Python and Rust).
fn how_to_log(timeline: &str) -> String {
    match timeline {
        TICK => format!(
            "log it with `rr.set_time(\"{TICK}\", sequence=stamp.tick)` or `set_time_sequence`"
        ),
        SIM_TIME => format!(
            "log it with `rr.set_time(\"{SIM_TIME}\", duration=stamp.sim_time_s)` or `set_duration_secs`"
        ),
        _ => "one timeline has one type in one recording".to_owned(),
    }
}
