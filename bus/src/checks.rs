//! The rules of [`Validate`] for every message type (the rules themselves are stated on
//! the trait): each type's finite numbers, counts within their arrays and known codes.

use crate::messages::*;
use crate::validate::{InvalidMessage, Validate};

impl Validate for Stamp {
    fn validate(&self) -> Result<(), InvalidMessage> {
        Check("Stamp").finite("sim_time_s", self.sim_time_s)
    }
}

impl Validate for Odometry {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("Odometry");
        c.stamp(&self.stamp)?;
        c.finite("v_mps", self.v_mps)?;
        c.finite("omega_radps", self.omega_radps)?;
        c.flag("scan_follows", self.scan_follows)
    }
}

impl Validate for LidarScan {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("LidarScan");
        c.stamp(&self.stamp)?;
        c.count("n_observations", self.n_observations, MAX_OBSERVATIONS)?;
        for (i, o) in self.observations().iter().enumerate() {
            c.finite_with(|| format!("observations[{i}].range_m"), o.range_m)?;
            c.finite_with(|| format!("observations[{i}].bearing_rad"), o.bearing_rad)?;
        }
        Ok(())
    }
}

impl Validate for PoseEstimate {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("PoseEstimate");
        c.stamp(&self.stamp)?;
        c.finite("x_m", self.x_m)?;
        c.finite("y_m", self.y_m)?;
        c.finite("heading_rad", self.heading_rad)?;
        for (i, &p) in self.covariance.iter().enumerate() {
            c.finite_with(|| format!("covariance[{i}]"), p)?;
        }
        c.finite("nis_sum", self.nis_sum)
    }
}

impl Validate for Path {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("Path");
        c.stamp(&self.stamp)?;
        c.count("n_segments", self.n_segments, MAX_SEGMENTS)?;
        c.count("n_waypoints", self.n_waypoints, MAX_WAYPOINTS)?;
        for (i, s) in self.segments().iter().enumerate() {
            if s.kind != SEGMENT_LINE && s.kind != SEGMENT_ARC {
                return Err(InvalidMessage::UnknownCode {
                    message: c.0,
                    field: format!("segments[{i}].kind"),
                    value: i64::from(s.kind),
                    allowed: "0 line, 1 arc",
                });
            }
            for (j, &a) in s.a.iter().enumerate() {
                c.finite_with(|| format!("segments[{i}].a[{j}]"), a)?;
            }
        }
        for (i, &s) in self.waypoints_s_m().iter().enumerate() {
            c.finite_with(|| format!("waypoint_s_m[{i}]"), s)?;
        }
        Ok(())
    }
}

impl Validate for Command {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("Command");
        c.stamp(&self.stamp)?;
        c.finite("v_mps", self.v_mps)?;
        c.finite("omega_radps", self.omega_radps)?;
        c.finite("target_x_m", self.target_x_m)?;
        c.finite("target_y_m", self.target_y_m)?;
        c.finite("cross_track_m", self.cross_track_m)?;
        c.finite("progress_m", self.progress_m)?;
        if self.segment_idx as usize >= MAX_SEGMENTS {
            return Err(InvalidMessage::CountOutOfRange {
                message: c.0,
                field: "segment_idx",
                value: u64::from(self.segment_idx),
                max: MAX_SEGMENTS as u64 - 1,
            });
        }
        c.flag("finished", self.finished)
    }
}

impl Validate for ReplanRequest {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("ReplanRequest");
        c.stamp(&self.stamp)?;
        c.finite("x_m", self.x_m)?;
        c.finite("y_m", self.y_m)?;
        c.finite("heading_rad", self.heading_rad)?;
        c.count("next_waypoint", self.next_waypoint, MAX_WAYPOINTS - 1)
    }
}

impl Validate for MissionStatus {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("MissionStatus");
        c.stamp(&self.stamp)?;
        c.count("waypoints_total", self.waypoints_total, MAX_WAYPOINTS)?;
        c.count(
            "waypoints_passed",
            self.waypoints_passed,
            self.waypoints_total as usize,
        )
    }
}

impl Validate for RunControl {
    fn validate(&self) -> Result<(), InvalidMessage> {
        Check("RunControl").stamp(&self.stamp)?;
        self.control_kind()?;
        self.node_id()?;
        Ok(())
    }
}

/// Validation helpers that name the message type in every error.
struct Check(&'static str);

impl Check {
    fn stamp(&self, stamp: &Stamp) -> Result<(), InvalidMessage> {
        self.finite("stamp.sim_time_s", stamp.sim_time_s)
    }

    fn finite(&self, field: &str, value: f64) -> Result<(), InvalidMessage> {
        self.finite_with(|| field.to_owned(), value)
    }

    /// Like `finite`, but the field path is only built on failure.
    fn finite_with(
        &self,
        field: impl FnOnce() -> String,
        value: f64,
    ) -> Result<(), InvalidMessage> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(InvalidMessage::NonFinite {
                message: self.0,
                field: field(),
                value,
            })
        }
    }

    fn count(&self, field: &'static str, value: u32, max: usize) -> Result<(), InvalidMessage> {
        if value as usize <= max {
            Ok(())
        } else {
            Err(InvalidMessage::CountOutOfRange {
                message: self.0,
                field,
                value: u64::from(value),
                max: max as u64,
            })
        }
    }

    fn flag(&self, field: &str, value: u32) -> Result<(), InvalidMessage> {
        if value <= 1 {
            Ok(())
        } else {
            Err(InvalidMessage::UnknownCode {
                message: self.0,
                field: field.to_owned(),
                value: i64::from(value),
                allowed: "0, 1",
            })
        }
    }
}
