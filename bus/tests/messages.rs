//! Validation rules and enum conversions of the message types (no shared memory).

mod common;

use bus::wire::Wire;
use bus::*;
use common::*;

/// The count field a validation refused as out of range, if that is why it failed.
fn count_out_of_range(result: Result<(), InvalidMessage>) -> Option<&'static str> {
    match result {
        Err(InvalidMessage::CountOutOfRange { field, .. }) => Some(field),
        _ => None,
    }
}

#[test]
fn sample_messages_of_every_type_are_valid() {
    assert_eq!(odometry(3).validate(), Ok(()));
    assert_eq!(lidar_scan(3).validate(), Ok(()));
    assert_eq!(pose_estimate(3).validate(), Ok(()));
    assert_eq!(path(3, 1).validate(), Ok(()));
    assert_eq!(command(3).validate(), Ok(()));
    assert_eq!(replan_request(3).validate(), Ok(()));
    assert_eq!(mission_status(3).validate(), Ok(()));
    assert_eq!(
        run_control(ControlKind::Stop, NodeId::Sim).validate(),
        Ok(())
    );
    // Zeroed messages are valid too, except RunControl, whose kind 0 is no kind.
    assert_eq!(LidarScan::zeroed().validate(), Ok(()));
    assert_eq!(Path::zeroed().validate(), Ok(()));
    assert!(RunControl::zeroed().validate().is_err());
}

#[test]
fn nan_and_infinity_are_rejected_with_the_field_named() {
    let mut o = odometry(1);
    o.omega_radps = f64::NAN;
    let e = o.validate().unwrap_err();
    assert_eq!(
        e.to_string(),
        "Odometry.omega_radps must be finite (got NaN)"
    );

    let mut p = pose_estimate(1);
    p.covariance[4] = f64::INFINITY;
    assert!(matches!(
        p.validate(),
        Err(InvalidMessage::NonFinite { message: "PoseEstimate", ref field, .. }) if field == "covariance[4]"
    ));

    let mut s = lidar_scan(1);
    s.observations[31].bearing_rad = f64::NEG_INFINITY;
    assert!(matches!(
        s.validate(),
        Err(InvalidMessage::NonFinite { ref field, .. }) if field == "observations[31].bearing_rad"
    ));

    let mut c = command(1);
    c.stamp.sim_time_s = f64::NAN;
    assert!(matches!(
        c.validate(),
        Err(InvalidMessage::NonFinite { ref field, .. }) if field == "stamp.sim_time_s"
    ));

    let mut r = replan_request(1);
    r.x_m = f64::INFINITY;
    assert!(matches!(
        r.validate(),
        Err(InvalidMessage::NonFinite { message: "ReplanRequest", ref field, .. }) if field == "x_m"
    ));

    let mut path = path(1, 1);
    path.segments[127].a[5] = f64::NAN;
    assert!(matches!(
        path.validate(),
        Err(InvalidMessage::NonFinite { ref field, .. }) if field == "segments[127].a[5]"
    ));
}

/// Every `f64` of the wire type `type_name` at `base`, as (byte offset, field path as
/// validation names it): each scalar, and the first element of each array (later entries
/// may lie past the message's count, and those are not checked).
fn f64_fields(type_name: &str, base: usize, prefix: &str, out: &mut Vec<(usize, String)>) {
    let types = schema();
    let t = types
        .iter()
        .find(|t| t.type_name == type_name)
        .expect("a nested type is in the schema");
    for f in t.fields {
        let path = match f.count {
            1 => format!("{prefix}{}", f.name),
            _ => format!("{prefix}{}[0]", f.name),
        };
        match f.ty {
            "f64" => out.push((base + f.offset, path)),
            "u32" | "i32" | "u64" | "f32" => {}
            nested => f64_fields(nested, base + f.offset, &format!("{path}."), out),
        }
    }
}

/// A NaN in any `f64` the schema declares makes `sample` invalid, naming that field; the
/// type's name.
fn assert_every_f64_is_checked<T: Wire + Validate + Copy>(sample: T) -> &'static str {
    let mut fields = Vec::new();
    f64_fields(T::SCHEMA.type_name, 0, "", &mut fields);
    assert!(!fields.is_empty(), "{}", T::SCHEMA.type_name);
    for (offset, path) in fields {
        assert!(
            offset + 8 <= std::mem::size_of::<T>(),
            "{path} lies inside the type"
        );
        let mut message = sample;
        // SAFETY: the schema's offsets come from `offset_of!`, so an f64 of `message` lies
        // at `offset`.
        unsafe {
            std::ptr::from_mut(&mut message)
                .cast::<u8>()
                .add(offset)
                .cast::<f64>()
                .write_unaligned(f64::NAN);
        }
        match message.validate() {
            Err(InvalidMessage::NonFinite { field, .. }) => {
                assert_eq!(field, path, "{}", T::SCHEMA.type_name)
            }
            other => panic!("{}.{path} = NaN gave {other:?}", T::SCHEMA.type_name),
        }
    }
    T::SCHEMA.type_name
}

#[test]
fn every_f64_the_schema_declares_is_checked() {
    let checked = [
        assert_every_f64_is_checked(stamp(3)),
        assert_every_f64_is_checked(odometry(3)),
        assert_every_f64_is_checked(lidar_scan(3)),
        assert_every_f64_is_checked(pose_estimate(3)),
        assert_every_f64_is_checked(path(3, 1)),
        assert_every_f64_is_checked(command(3)),
        assert_every_f64_is_checked(replan_request(3)),
        assert_every_f64_is_checked(mission_status(3)),
        assert_every_f64_is_checked(run_control(ControlKind::Stop, NodeId::Sim)),
    ];
    // Every type of the schema was walked: on its own, or inside one that was.
    let nested: Vec<&str> = schema()
        .iter()
        .filter(|t| checked.contains(&t.type_name))
        .flat_map(|t| t.fields.iter().map(|f| f.ty))
        .collect();
    for t in schema() {
        assert!(
            checked.contains(&t.type_name) || nested.contains(&t.type_name),
            "{} is not walked",
            t.type_name
        );
    }
}

#[test]
fn entries_past_the_count_are_not_checked() {
    let mut s = lidar_scan(1);
    s.n_observations = 2;
    s.observations[2].range_m = f64::NAN;
    assert_eq!(s.validate(), Ok(()));
    assert_eq!(s.observations().len(), 2);

    let mut p = path(1, 1);
    p.n_segments = 1;
    p.segments[1].kind = 9;
    p.waypoint_s_m[3] = f64::NAN;
    assert_eq!(p.validate(), Ok(()));
}

#[test]
fn counts_beyond_the_arrays_are_rejected() {
    let mut s = lidar_scan(1);
    s.n_observations = MAX_OBSERVATIONS as u32 + 1;
    assert_eq!(
        s.validate(),
        Err(InvalidMessage::CountOutOfRange {
            message: "LidarScan",
            field: "n_observations",
            value: 33,
            max: 32
        })
    );
    let mut s = lidar_scan(1);
    s.n_observations = u32::MAX;
    // The slice helpers clamp instead of panicking.
    assert_eq!(s.observations().len(), MAX_OBSERVATIONS);

    let mut r = replan_request(1);
    r.next_waypoint = MAX_WAYPOINTS as u32;
    assert_eq!(count_out_of_range(r.validate()), Some("next_waypoint"));
    r.next_waypoint = MAX_WAYPOINTS as u32 - 1;
    assert_eq!(r.validate(), Ok(()));
    r.heading_rad = f64::NAN;
    assert!(r.validate().is_err());

    let mut p = path(1, 1);
    p.n_waypoints = 33;
    assert_eq!(count_out_of_range(p.validate()), Some("n_waypoints"));
    let mut p = path(1, 1);
    p.n_segments = 129;
    assert_eq!(count_out_of_range(p.validate()), Some("n_segments"));

    let mut c = command(1);
    c.segment_idx = MAX_SEGMENTS as u32;
    assert_eq!(count_out_of_range(c.validate()), Some("segment_idx"));
    c.segment_idx = MAX_SEGMENTS as u32 - 1;
    assert_eq!(c.validate(), Ok(()));
}

#[test]
fn unknown_codes_and_flags_are_rejected() {
    let mut r = run_control(ControlKind::Ready, NodeId::Planner);
    r.kind = 7;
    assert!(
        matches!(r.validate(), Err(InvalidMessage::UnknownCode { ref field, value: 7, .. }) if field == "kind")
    );
    r.kind = ControlKind::Heartbeat.code();
    r.node = 6;
    assert!(
        matches!(r.validate(), Err(InvalidMessage::UnknownCode { ref field, value: 6, .. }) if field == "node")
    );
    // The allowed codes as docs/protocol.md lists them.
    assert_eq!(
        r.validate().unwrap_err().to_string(),
        "RunControl.node has unknown code 6 (allowed: 0 launcher, 1 sim, 2 estimator, \
         3 planner, 4 controller)"
    );
    r.kind = 0;
    assert!(
        r.validate()
            .unwrap_err()
            .to_string()
            .ends_with("(allowed: 1 Ready, 2 Start, 3 Stop, 4 Heartbeat, 5 Finished, 6 Leaving)")
    );

    let mut o = odometry(1);
    o.scan_follows = 2;
    assert!(o.validate().is_err());
    let mut c = command(1);
    c.finished = 3;
    assert!(c.validate().is_err());
    let mut p = path(1, 1);
    p.segments[0].kind = 2;
    assert!(
        matches!(p.validate(), Err(InvalidMessage::UnknownCode { ref field, value: 2, .. }) if field == "segments[0].kind")
    );
}

#[test]
fn control_codes_round_trip_and_match_the_documented_numbers() {
    let expected_kinds = [
        (ControlKind::Ready, 1),
        (ControlKind::Start, 2),
        (ControlKind::Stop, 3),
        (ControlKind::Heartbeat, 4),
        (ControlKind::Finished, 5),
        (ControlKind::Leaving, 6),
    ];
    for (k, code) in expected_kinds {
        assert_eq!(k.code(), code);
        assert_eq!(ControlKind::try_from(code), Ok(k));
    }
    assert!(ControlKind::try_from(0).is_err());
    for (i, n) in NodeId::ALL.into_iter().enumerate() {
        assert_eq!(n.code(), i as u32);
        assert_eq!(NodeId::from_code(i as u32), Some(n));
    }
    // v1 had 5 External; an outside node sends the id of the role it takes.
    assert_eq!(NodeId::from_code(5), None);
    assert_eq!(NodeId::Estimator.name(), "estimator");
    assert_eq!(ControlKind::from_code(7), None);

    let r = RunControl::new(ControlKind::Finished, NodeId::Sim, 2, 9);
    assert_eq!(r.control_kind(), Ok(ControlKind::Finished));
    assert_eq!(r.node_id(), Ok(NodeId::Sim));
    assert_eq!((r.kind, r.node, r.code, r.value), (5, 1, 2, 9));
}

#[test]
fn sizes_match_the_documented_layouts() {
    use core::mem::{align_of, size_of};
    let sizes = [
        (size_of::<Stamp>(), 24),
        (size_of::<Odometry>(), 48),
        (size_of::<LidarScan>(), 800),
        (size_of::<PoseEstimate>(), 184),
        (size_of::<Path>(), 7464),
        (size_of::<Command>(), 80),
        (size_of::<ReplanRequest>(), 56),
        (size_of::<MissionStatus>(), 32),
        (size_of::<RunControl>(), 48),
    ];
    for (got, want) in sizes {
        assert_eq!(got, want);
    }
    assert_eq!(align_of::<LidarScan>(), 8);
    assert_eq!(align_of::<Path>(), 8);
}

#[test]
fn topics_have_distinct_service_names_and_the_documented_qos() {
    let names: std::collections::HashSet<_> = Topic::ALL.iter().map(|t| t.service_name()).collect();
    assert_eq!(names.len(), Topic::ALL.len());
    assert_eq!(Topic::LidarScan.service_name(), "lidar_scan");
    assert_eq!(Topic::Path.qos().history_size, 1);
    assert_eq!(Topic::MissionStatus.qos().history_size, 1);
    assert!(Topic::RunControl.qos().subscriber_max_buffer_size >= 5 * 8);
    for t in Topic::ALL {
        let q = t.qos();
        assert!(q.subscriber_max_buffer_size >= 4, "{t:?}");
        assert!(
            q.enable_safe_overflow,
            "{t:?}: the publisher must never block"
        );
        if q.history_size == 0 {
            assert!(q.subscriber_max_buffer_size >= 16, "{t:?}");
        }
    }
    assert_eq!(Odometry::TOPIC, Topic::Odometry);
    assert_eq!(RunControl::TOPIC, Topic::RunControl);
}

#[test]
fn run_ids_map_to_prefixes_and_bad_ids_are_rejected() {
    assert_eq!(run_prefix("run-42").unwrap(), "bikeloop_run-42_");
    let long = "a".repeat(MAX_RUN_ID_LEN);
    assert!(run_config(&long).is_ok());
    for bad in [
        "",
        "a_b",
        "a/b",
        "a b",
        "é",
        &"a".repeat(MAX_RUN_ID_LEN + 1),
    ] {
        let e = run_config(bad).unwrap_err();
        assert!(matches!(e, BusError::InvalidRunId { .. }), "{bad:?}: {e}");
    }
    let e = run_prefix("x_y").unwrap_err().to_string();
    assert!(e.contains("'_'") && e.contains("\"x_y\""), "{e}");
    let cfg = run_config("abc").unwrap();
    assert_eq!(cfg.global.prefix.to_string(), "bikeloop_abc_");
}

#[test]
fn a_mission_status_counts_no_more_waypoints_than_the_mission_has() {
    let mut status = mission_status(4);
    status.waypoints_passed = status.waypoints_total;
    assert_eq!(status.validate(), Ok(()));
    status.waypoints_passed = status.waypoints_total + 1;
    assert_eq!(
        count_out_of_range(status.validate()),
        Some("waypoints_passed")
    );
    status.waypoints_total = MAX_WAYPOINTS as u32 + 1;
    assert_eq!(
        count_out_of_range(status.validate()),
        Some("waypoints_total")
    );
}
