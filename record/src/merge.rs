//! Merging the nodes' part files into one `recording.rrd`.
//!
//! Every node of a multi-process run writes its own part (same application id, the run id
//! as recording id). This reads each part's messages and writes them all into one file,
//! with one store-info message per store and a fresh footer, so `rerun recording.rrd`
//! opens one recording and `rerun rrd verify` passes. A part cut short (its node was
//! killed) contributes what it holds up to the cut; the report says so.

use std::collections::HashSet;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;
use rerun::external::re_log_encoding::{DecoderApp, Encoder, EncodingOptions};
use rerun::log::LogMsg;

/// What a merge did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MergeReport {
    /// Messages written.
    pub messages: usize,
    /// Parts that ended early (no footer, or a cut message), with the reason.
    pub truncated: Vec<(PathBuf, String)>,
    /// Parts that did not exist (a node that never started recording).
    pub missing: Vec<PathBuf>,
}

/// Merges `parts` (in order) into `out`.
pub fn merge_parts(parts: &[PathBuf], out: &Path) -> anyhow::Result<MergeReport> {
    let mut report = MergeReport::default();
    let mut messages: Vec<LogMsg> = Vec::new();
    let mut stores_seen = HashSet::new();
    for part in parts {
        let file = match std::fs::File::open(part) {
            Ok(file) => file,
            Err(err) if err.kind() == std::io::ErrorKind::NotFound => {
                report.missing.push(part.clone());
                continue;
            }
            Err(err) => {
                return Err(err).with_context(|| format!("cannot read {}", part.display()));
            }
        };
        for message in DecoderApp::decode_lazy(BufReader::new(file)) {
            match message {
                Ok(LogMsg::SetStoreInfo(info)) => {
                    if stores_seen.insert(info.info.store_id.clone()) {
                        messages.push(LogMsg::SetStoreInfo(info));
                    }
                }
                Ok(message) => messages.push(message),
                Err(err) => {
                    report.truncated.push((part.clone(), err.to_string()));
                    break;
                }
            }
        }
    }
    let file = std::fs::File::create(out)
        .with_context(|| format!("cannot create the recording {}", out.display()))?;
    let mut writer = BufWriter::new(file);
    let mut encoder = Encoder::new_eager(
        rerun::external::re_build_info::CrateVersion::LOCAL,
        EncodingOptions::PROTOBUF_COMPRESSED,
        &mut writer,
    )
    .context("cannot start the merged recording")?;
    for message in &messages {
        encoder
            .append(message)
            .with_context(|| format!("cannot write {}", out.display()))?;
    }
    encoder
        .finish()
        .with_context(|| format!("cannot finish {}", out.display()))?;
    drop(encoder);
    writer
        .flush()
        .with_context(|| format!("cannot write {}", out.display()))?;
    report.messages = messages.len();
    Ok(report)
}
