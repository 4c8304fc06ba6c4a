//! Topics, their quality of service, and run isolation: [`Topic`], [`Qos`], [`run_config`].
//!
//! **One function decides the QoS of every service** ([`Topic::qos`], applied by
//! `service.rs`), and every bikeloop process goes through it, so
//! the first process to create a service and every later one that opens it agree. iceoryx2
//! checks the explicitly set values of an existing service as minimums; a foreign program
//! that *creates* a service with smaller values makes our open fail with a clear error
//! (so outside programs should open, not create, or use exactly the QoS that
//! `bikeloop bus schema --format json` lists).
//!
//! **Isolation.** Each run id maps to its own iceoryx2 `global.prefix`
//! (`bikeloop_<run_id>_`); every shared-memory object, socket and node file of the run
//! carries it, so two runs never see each other's services or nodes. Run ids are 1 to
//! [`MAX_RUN_ID_LEN`] characters of `[A-Za-z0-9-]`: no `_`, so that no run's prefix is a
//! prefix of another's (cleanup matches files by prefix), and short enough that the
//! longest unix-socket path stays under the 108-byte `sun_path` limit.
//!
//! The configuration starts from iceoryx2's built-in defaults, *not* from an
//! `iceoryx2.toml` found in the working directory or the user's home, so that every
//! process of a run has the same settings wherever it was started.
//!
//! This file does not open services (`service.rs`), create ports (`transport.rs`) nor
//! remove files (`cleanup.rs`).

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, SemanticString};

use crate::error::BusError;

/// Longest accepted run id.
pub const MAX_RUN_ID_LEN: usize = 32;

/// Every bikeloop topic. Each is one iceoryx2 publish-subscribe service plus an event
/// service of the same name (used to wake blocked subscribers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// [`crate::Odometry`] from the sim.
    Odometry,
    /// [`crate::LidarScan`] from the sim.
    LidarScan,
    /// [`crate::PoseEstimate`] from the estimator.
    PoseEstimate,
    /// [`crate::Path`] from the planner (latched).
    Path,
    /// [`crate::Command`] from the controller.
    Command,
    /// [`crate::ReplanRequest`] from the controller to the planner.
    ReplanRequest,
    /// [`crate::MissionStatus`] from the sim (latched): the waypoints its referee counted.
    MissionStatus,
    /// [`crate::RunControl`] from every node and the launcher.
    RunControl,
}

/// The quality of service of one topic (see [`Topic::qos`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Qos {
    /// Samples a late subscriber receives on connecting (0 = none).
    pub history_size: usize,
    /// Queue length per subscriber.
    pub subscriber_max_buffer_size: usize,
    /// `true`: a full queue overwrites its oldest sample (the publisher never blocks).
    pub enable_safe_overflow: bool,
    /// Samples one subscriber may hold at once.
    pub subscriber_max_borrowed_samples: usize,
    /// Publishers the service admits: exactly one per publishing process of a run
    /// ([`Topic::publishers`]), so that once a run's nodes have opened their ports, no
    /// other process can publish on its bus.
    pub max_publishers: usize,
    /// Subscribers the service admits (readers cannot write, so there is room for
    /// listeners such as `examples/python/pose_listener.py`).
    pub max_subscribers: usize,
}

/// What one row of [`TOPICS`] says about a topic.
struct TopicInfo {
    topic: Topic,
    name: &'static str,
    publishers: &'static [&'static str],
    subscribers: &'static [&'static str],
    kind: QosKind,
}

/// The three kinds of service a topic can be.
#[derive(Clone, Copy)]
enum QosKind {
    /// Per-tick data: no history, a queue of 16.
    Stream,
    /// The last sample reaches late subscribers: history 1, a queue of 4.
    Latched,
    /// Run control: a queue of 64.
    Control,
}

/// Every topic, once: name, publishers, subscribers and the kind of its QoS. Everything
/// [`Topic`] says about a topic is read from here.
const TOPICS: [TopicInfo; 8] = [
    TopicInfo {
        topic: Topic::Odometry,
        name: "odometry",
        publishers: &["sim"],
        subscribers: &["estimator"],
        kind: QosKind::Stream,
    },
    TopicInfo {
        topic: Topic::LidarScan,
        name: "lidar_scan",
        publishers: &["sim"],
        subscribers: &["estimator"],
        kind: QosKind::Stream,
    },
    TopicInfo {
        topic: Topic::PoseEstimate,
        name: "pose_estimate",
        publishers: &["estimator"],
        subscribers: &["controller", "sim"],
        kind: QosKind::Stream,
    },
    TopicInfo {
        topic: Topic::Path,
        name: "path",
        publishers: &["planner"],
        subscribers: &["controller", "sim"],
        kind: QosKind::Latched,
    },
    TopicInfo {
        topic: Topic::Command,
        name: "command",
        publishers: &["controller"],
        subscribers: &["sim"],
        kind: QosKind::Stream,
    },
    TopicInfo {
        topic: Topic::ReplanRequest,
        name: "replan_request",
        publishers: &["controller"],
        subscribers: &["planner"],
        kind: QosKind::Stream,
    },
    TopicInfo {
        topic: Topic::MissionStatus,
        name: "mission_status",
        publishers: &["sim"],
        subscribers: &["controller"],
        kind: QosKind::Latched,
    },
    TopicInfo {
        topic: Topic::RunControl,
        name: "run_control",
        publishers: &["launcher", "sim", "estimator", "planner", "controller"],
        subscribers: &["launcher", "sim", "estimator", "planner", "controller"],
        kind: QosKind::Control,
    },
];

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 8] = {
        let mut all = [Topic::Odometry; 8];
        let mut i = 0;
        while i < TOPICS.len() {
            all[i] = TOPICS[i].topic;
            i += 1;
        }
        all
    };

    const fn info(self) -> &'static TopicInfo {
        // The table is in declaration order (a test checks it).
        &TOPICS[self as usize]
    }

    /// The iceoryx2 service name (the same for the publish-subscribe and the event service).
    pub const fn service_name(self) -> &'static str {
        self.info().name
    }

    /// Who publishes on this topic (node names) in a run: one publisher port each.
    pub const fn publishers(self) -> &'static [&'static str] {
        self.info().publishers
    }

    /// Who subscribes to this topic in a run (the planner reads the odometry only when a
    /// process fault targets it, for the sim's clock).
    pub const fn subscribers(self) -> &'static [&'static str] {
        self.info().subscribers
    }

    /// The QoS of this topic; the one place it is decided.
    ///
    /// - Streams (odometry, scan, estimate, command, re-plan requests): no history, a
    ///   queue of 16, **safe overflow on**: the publisher never blocks, whatever a
    ///   subscriber does (a dead or stuck node cannot hang the sim, unlike
    ///   `RetryUntilDelivered`), and a slow reader in real-time mode gets the newest data.
    ///   Lockstep has at most one sample per topic in flight, so nothing is overwritten
    ///   there. Every overwritten sample is a `seq` gap that the subscriber counts in
    ///   `dropped`.
    /// - Latched (path, mission status): history 1, so a late subscriber gets the current
    ///   value as soon as the publisher next sends or calls `update_connections`.
    /// - RunControl: a queue of 64 (ready/stop/heartbeat of all nodes).
    /// - Publishers: exactly one per process that [`Topic::publishers`] names (each node
    ///   sends its run control from one port), so a stray process cannot open another.
    pub const fn qos(self) -> Qos {
        let info = self.info();
        let stream = Qos {
            history_size: 0,
            subscriber_max_buffer_size: 16,
            enable_safe_overflow: true,
            subscriber_max_borrowed_samples: 2,
            max_publishers: info.publishers.len(),
            max_subscribers: 8,
        };
        match info.kind {
            QosKind::Stream => stream,
            QosKind::Latched => Qos {
                history_size: 1,
                subscriber_max_buffer_size: 4,
                ..stream
            },
            QosKind::Control => Qos {
                subscriber_max_buffer_size: 64,
                ..stream
            },
        }
    }
}

/// The iceoryx2 prefix of a run: `bikeloop_<run_id>_`, after checking the id.
pub fn run_prefix(run_id: &str) -> Result<String, BusError> {
    let bad = |reason: &str| BusError::InvalidRunId {
        run_id: run_id.to_owned(),
        reason: reason.to_owned(),
    };
    if run_id.is_empty() || run_id.len() > MAX_RUN_ID_LEN {
        return Err(bad(&format!(
            "must be 1 to {MAX_RUN_ID_LEN} characters long (got {})",
            run_id.len()
        )));
    }
    if let Some(c) = run_id
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '-'))
    {
        return Err(bad(&format!(
            "may contain only ASCII letters, digits and '-' (found {c:?})"
        )));
    }
    Ok(format!("{}_{run_id}_", crate::APPLICATION))
}

/// The folder of this user's bikeloop runs on this machine: `/dev/shm/bikeloop-<uid>/`,
/// on tmpfs like the runs' shared memory itself. It holds iceoryx2's files (its
/// `global.root_path`: node and service files, event sockets) and the run locks (`runs/`).
///
/// Not iceoryx2's default `/tmp/iceoryx2/`: iceoryx2 `fsync`s every node and service
/// file it creates, which costs 3-4 ms each on this project's VM disk, 70 ms of a run's
/// start-up; on tmpfs it costs nothing. One folder per user keeps other users' runs apart.
pub fn runs_root() -> std::path::PathBuf {
    // SAFETY: getuid has no preconditions and cannot fail.
    let uid = unsafe { libc::getuid() };
    std::path::PathBuf::from(format!("/dev/shm/{}-{uid}/", crate::APPLICATION))
}

/// The iceoryx2 configuration of a run: built-in defaults with `global.prefix` set to
/// [`run_prefix`] and `global.root_path` to [`runs_root`], without iceoryx2's own
/// dead-node cleanup. Every process of the run must use the same prefix and root.
pub fn run_config(run_id: &str) -> Result<Config, BusError> {
    let prefix = run_prefix(run_id)?;
    let mut config = Config::default();
    config.global.prefix = FileName::new(prefix.as_bytes())
        .map_err(|e| BusError::iceoryx(format!("prefix {prefix:?} of run {run_id:?}"), e))?;
    let root = runs_root();
    let root_text = root.to_string_lossy().into_owned();
    let path = iceoryx2::prelude::Path::new(root_text.as_bytes())
        .map_err(|e| BusError::iceoryx(format!("root path {root_text:?}"), e))?;
    config.global.set_root_path(&path);
    // iceoryx2 looks for dead nodes at every node creation and service open, which
    // cost the four nodes' start-up some 10-20 ms; the launcher removes a run's dead
    // nodes itself, before and after the run (`cleanup.rs`).
    config.global.service.cleanup_dead_nodes_on_open = false;
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_topic_table_is_in_declaration_order() {
        for (i, row) in TOPICS.iter().enumerate() {
            assert_eq!(row.topic as usize, i, "{}", row.name);
        }
        assert_eq!(Topic::ALL.len(), TOPICS.len());
    }

    #[test]
    fn each_publisher_has_exactly_one_port() {
        for topic in Topic::ALL {
            assert_eq!(topic.qos().max_publishers, topic.publishers().len());
        }
        assert_eq!(Topic::Command.qos().max_publishers, 1);
        assert_eq!(Topic::RunControl.qos().max_publishers, 5);
    }
}
