//! [`Contract`]: the node protocol as data, for outside programs (`bikeloop bus schema`):
//! the protocol version and layout hash, every wire type's layout, the topics with their
//! publishers, subscribers and QoS, the control codes, and every timeout. The Python
//! package's `schema.json` is this, and `docs/protocol.md`'s tables are its Markdown form;
//! both are compared with it in the tests, so none of them drifts from the code.

use std::fmt::Write as _;

use serde::Serialize;

use crate::protocol::{
    ENVIRONMENT, FINISH_GRACE, FINISHED_LINGER, HEARTBEAT_PERIOD, HUNG_AFTER, ICEORYX2_ROOT,
    LOCKSTEP_TIMEOUT, PROTOCOL_VERSION, READY_PERIOD, RUN_LOCK, STARTUP_TIMEOUT, STOP_GRACE,
    StopReason, WAIT_SLICE,
};

/// The node protocol, as `bikeloop bus schema --format json` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct Contract {
    /// `PROTOCOL_VERSION`: every Ready carries it in `code`.
    pub protocol_version: u32,
    /// `bus::layout_hash()` in hex: every Ready carries it in `value`.
    pub layout_hash: String,
    /// The run's iceoryx2 prefix, with `<run_id>` to fill in.
    pub prefix: &'static str,
    /// Longest run id.
    pub max_run_id_len: usize,
    /// Every wire type.
    pub types: Vec<bus::wire::TypeSchema>,
    /// Every topic.
    pub topics: Vec<TopicContract>,
    /// `RunControl.kind` codes.
    pub control_kinds: Vec<Code>,
    /// `RunControl.node` codes.
    pub node_ids: Vec<Code>,
    /// A Stop's `RunControl.code`.
    pub stop_reasons: Vec<Code>,
    /// A Finished's `RunControl.code`: why the run ended.
    pub end_reasons: Vec<Code>,
    /// Every timeout and period of the protocol, in milliseconds.
    pub timeouts_ms: Vec<Timeout>,
    /// The environment the launcher gives the nodes it starts.
    pub environment: Vec<EnvVar>,
    /// Where a run's launcher holds its lock (`<uid>`, `<run_id>` to fill in).
    pub run_lock: &'static str,
    /// iceoryx2's `global.root_path` (`<uid>` to fill in).
    pub iceoryx2_root: &'static str,
}

/// One environment variable a started node gets.
#[derive(Debug, Clone, Serialize)]
pub struct EnvVar {
    /// Its name.
    pub name: &'static str,
    /// What it holds.
    pub meaning: &'static str,
}

/// One topic.
#[derive(Debug, Clone, Serialize)]
pub struct TopicContract {
    /// The iceoryx2 service name (the same for its event service).
    pub name: &'static str,
    /// The wire type published on it.
    #[serde(rename = "type")]
    pub message: &'static str,
    /// Who publishes.
    pub publishers: &'static [&'static str],
    /// Who subscribes.
    pub subscribers: &'static [&'static str],
    /// Its QoS (open or create the service with exactly these).
    pub qos: bus::Qos,
}

/// A named wire code.
#[derive(Debug, Clone, Serialize)]
pub struct Code {
    /// Its name.
    pub name: String,
    /// Its value.
    pub code: i64,
}

/// A named duration.
#[derive(Debug, Clone, Serialize)]
pub struct Timeout {
    /// Its name (the constant in `shell/src/protocol.rs`, lower case).
    pub name: &'static str,
    /// Milliseconds.
    pub ms: u128,
    /// What it bounds.
    pub meaning: &'static str,
}

/// The contract of this build.
pub fn contract() -> Contract {
    let code = |name: &str, code: i64| Code {
        name: name.to_owned(),
        code,
    };
    let timeout = |name, duration: std::time::Duration, meaning| Timeout {
        name,
        ms: duration.as_millis(),
        meaning,
    };
    Contract {
        protocol_version: PROTOCOL_VERSION,
        layout_hash: format!("{:016x}", bus::layout_hash()),
        prefix: "bikeloop_<run_id>_",
        max_run_id_len: bus::MAX_RUN_ID_LEN,
        types: bus::schema(),
        topics: bus::Topic::ALL
            .iter()
            .map(|t| TopicContract {
                name: t.service_name(),
                message: t.message(),
                publishers: t.publishers(),
                subscribers: t.subscribers(),
                qos: t.qos(),
            })
            .collect(),
        control_kinds: bus::ControlKind::ALL
            .iter()
            .map(|k| code(k.name(), i64::from(k.code())))
            .collect(),
        node_ids: bus::NodeId::ALL
            .iter()
            .map(|n| code(n.name(), i64::from(n.code())))
            .collect(),
        stop_reasons: StopReason::ALL
            .iter()
            .map(|r| code(r.name(), i64::from(r.code())))
            .collect(),
        end_reasons: runtime::node::EndReason::ALL
            .iter()
            .map(|r| code(r.name(), i64::from(r.code())))
            .collect(),
        timeouts_ms: vec![
            timeout(
                "startup_timeout",
                STARTUP_TIMEOUT,
                "from spawn to every node's Ready (bikeloop run --startup-timeout)",
            ),
            timeout(
                "ready_period",
                READY_PERIOD,
                "a node repeats Ready this often until Start",
            ),
            timeout(
                "heartbeat_period",
                HEARTBEAT_PERIOD,
                "everyone (the launcher too) sends a Heartbeat this often after Start",
            ),
            timeout(
                "hung_after",
                HUNG_AFTER,
                "silence on run_control after which a node (or the launcher) counts as hung",
            ),
            timeout(
                "lockstep_timeout",
                LOCKSTEP_TIMEOUT,
                "a lockstep node's wait for its next input",
            ),
            timeout(
                "stop_grace",
                STOP_GRACE,
                "after a failure's Stop, before the launcher kills what is left",
            ),
            timeout(
                "finish_grace",
                FINISH_GRACE,
                "after the normal end's Stop, before the launcher kills what is left",
            ),
            timeout(
                "finished_linger",
                FINISHED_LINGER,
                "the sim waits this long after Finished for Stop",
            ),
            timeout(
                "wait_slice",
                WAIT_SLICE,
                "one blocking wait of a node's loop before it looks at Stop again",
            ),
        ],
        environment: ENVIRONMENT
            .iter()
            .map(|(name, meaning)| EnvVar { name, meaning })
            .collect(),
        run_lock: RUN_LOCK,
        iceoryx2_root: ICEORYX2_ROOT,
    }
}

impl Contract {
    /// The tables of `docs/protocol.md` (between its `generated` markers).
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "Protocol version **{}**, layout hash `{}`.\n",
            self.protocol_version, self.layout_hash
        );
        let _ = writeln!(out, "| environment variable | what it holds |\n|---|---|");
        for v in &self.environment {
            let _ = writeln!(out, "| `{}` | {} |", v.name, v.meaning);
        }
        let _ = writeln!(
            out,
            "\niceoryx2's `global.root_path`: `{}`; the run's lock: `{}`.\n",
            self.iceoryx2_root, self.run_lock
        );
        let _ = writeln!(out, "| timeout | ms | what it bounds |\n|---|---|---|");
        for t in &self.timeouts_ms {
            let _ = writeln!(out, "| `{}` | {} | {} |", t.name, t.ms, t.meaning);
        }
        let _ = writeln!(
            out,
            "\n| topic | type | published by | read by | history | queue | publishers at most |\n|---|---|---|---|---|---|---|"
        );
        for t in &self.topics {
            let _ = writeln!(
                out,
                "| `{}` | `{}` | {} | {} | {} | {} | {} |",
                t.name,
                t.message,
                t.publishers.join(", "),
                t.subscribers.join(", "),
                t.qos.history_size,
                t.qos.subscriber_max_buffer_size,
                t.qos.max_publishers
            );
        }
        for (title, codes) in [
            ("`RunControl.kind`", &self.control_kinds),
            ("`RunControl.node`", &self.node_ids),
            ("Stop's `code`", &self.stop_reasons),
            ("Finished's `code` (end reason)", &self.end_reasons),
        ] {
            let listed: Vec<String> = codes
                .iter()
                .map(|c| format!("{} {}", c.code, c.name))
                .collect();
            let _ = writeln!(out, "\n{title}: {}.", listed.join(", "));
        }
        for t in &self.types {
            let _ = writeln!(
                out,
                "\n**`{}`** ({} bytes, aligned to {}): {}\n\n| offset | field | type | doc |\n|---|---|---|---|",
                t.type_name,
                t.size,
                t.align,
                one_line(t.doc)
            );
            for f in t.fields {
                let ty = if f.count == 1 {
                    f.ty.to_owned()
                } else {
                    format!("{} x {}", f.count, f.ty)
                };
                let _ = writeln!(
                    out,
                    "| {} | `{}` | {ty} | {} |",
                    f.offset,
                    f.name,
                    one_line(f.doc)
                );
            }
        }
        out
    }
}

/// A doc comment on one line (table cells hold no newlines or pipes).
fn one_line(doc: &str) -> String {
    doc.split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace('|', "\\|")
}
