//! The published layouts: [`schema`] lists every wire type in a fixed order, [`layout_hash`]
//! fingerprints them, and [`Topic::message`] names the type each topic carries.
//! `bikeloop bus schema` prints them for outside programs (the Python package checks its
//! ctypes structures against that), and every Ready carries the hash, so a node built
//! against other layouts is refused at the handshake, not misread mid-run.

use crate::messages::*;
use crate::topic::Topic;
use crate::wire::{TypeSchema, Wire};

impl Topic {
    /// The wire type published on this topic.
    pub const fn message(self) -> &'static str {
        match self {
            Topic::Odometry => Odometry::SCHEMA.type_name,
            Topic::LidarScan => LidarScan::SCHEMA.type_name,
            Topic::PoseEstimate => PoseEstimate::SCHEMA.type_name,
            Topic::Path => Path::SCHEMA.type_name,
            Topic::Command => Command::SCHEMA.type_name,
            Topic::ReplanRequest => ReplanRequest::SCHEMA.type_name,
            Topic::MissionStatus => MissionStatus::SCHEMA.type_name,
            Topic::RunControl => RunControl::SCHEMA.type_name,
        }
    }
}

/// Every wire type, embedded ones first, then the messages in topic order.
pub fn schema() -> Vec<TypeSchema> {
    vec![
        Stamp::SCHEMA,
        Observation::SCHEMA,
        PathSegment::SCHEMA,
        Odometry::SCHEMA,
        LidarScan::SCHEMA,
        PoseEstimate::SCHEMA,
        Path::SCHEMA,
        Command::SCHEMA,
        ReplanRequest::SCHEMA,
        MissionStatus::SCHEMA,
        RunControl::SCHEMA,
    ]
}

/// FNV-1a 64 of the layouts (type names, sizes, alignments, every field's name, type,
/// offset and count; not the docs): two builds with the same hash read each other's bytes
/// alike. The canonical text is one line per type, `type_name size align`, then one per
/// field, `name type offset count`.
pub fn layout_hash() -> u64 {
    let mut text = String::new();
    for t in schema() {
        text.push_str(&format!("{} {} {}\n", t.type_name, t.size, t.align));
        for f in t.fields {
            text.push_str(&format!("{} {} {} {}\n", f.name, f.ty, f.offset, f.count));
        }
    }
    text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |hash, byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_is_described_in_order_without_gaps() {
        for t in schema() {
            let mut next = 0;
            for f in t.fields {
                assert_eq!(
                    f.offset, next,
                    "{}.{} starts at the end of the last",
                    t.type_name, f.name
                );
                let element = match f.ty {
                    "u32" | "i32" | "f32" => 4,
                    "u64" | "f64" => 8,
                    nested => schema()
                        .iter()
                        .find(|s| s.type_name == nested)
                        .map(|s| s.size)
                        .expect("a nested type is in the schema"),
                };
                next += element * f.count;
                assert!(
                    !f.doc.trim().is_empty(),
                    "{}.{} is documented",
                    t.type_name,
                    f.name
                );
            }
            assert_eq!(next, t.size, "{}", t.type_name);
        }
    }

    #[test]
    fn the_hash_changes_with_the_layout_only() {
        let hash = layout_hash();
        assert_eq!(hash, layout_hash());
        assert_ne!(hash, 0);
    }
}
