//! The printed report of [`super::tune`]: [`TuneReport::table`], what was identified step
//! by step, the bounds, and the before/after figures of the held-out part with NIS beside
//! NEES and, where they disagree, what that means.

use std::fmt::Write as _;

use super::{Score, TuneReport};
use crate::consistency::what_disagreement_means;

impl TuneReport {
    /// The before/after table of the held-out part, with what was identified.
    pub fn table(&self) -> String {
        let mut out = String::new();
        self.split_line(&mut out);
        self.model_lines(&mut out);
        self.landmark_table(&mut out);
        let errors = self.model_errors();
        if errors.is_empty() {
            let _ = writeln!(out, "every tuned value is within its physical bound");
        }
        for error in errors {
            let _ = writeln!(out, "{error}");
        }
        score_table(&mut out, [("before", &self.before), ("after", &self.after)]);
        out
    }

    fn split_line(&self, out: &mut String) {
        let held_out = self.total_samples - self.tune_samples;
        let _ = writeln!(
            out,
            "tuned on samples 1..{}, scored on {} (held out: {}); truth heading glitches: {} \
             ({} in the scored part, left out of heading and NEES)",
            self.tune_samples,
            if held_out > 0 {
                format!("{}..{}", self.tune_samples + 1, self.total_samples)
            } else {
                "the same samples".to_owned()
            },
            held_out,
            self.heading_glitches,
            self.heading_glitches_held_out,
        );
    }

    fn model_lines(&self, out: &mut String) {
        let o = &self.odometry;
        let _ = writeln!(
            out,
            "odometry ({} windows of {:.3} s, {} left out): delay {:.2} s (heading spread \
             {:.4} -> {:.4} rad), turn-rate scale {:.3}; v_var {:.3e}, om_var {:.3e} (per step \
             {:.3e}, {:.3e}); bias {:+.4} m and {:+.4} rad per window; outliers {:.1} %",
            o.windows,
            o.window_s,
            o.windows_excluded,
            o.delay_s,
            o.heading_sigma_undelayed_rad,
            o.heading_sigma_delayed_rad,
            o.turn_rate_scale,
            o.v_var,
            o.om_var,
            o.v_var_per_step,
            o.om_var_per_step,
            o.along_track_bias_m,
            o.heading_bias_rad,
            100.0 * o.outlier_fraction,
        );
        let r = &self.range;
        let _ = writeln!(
            out,
            "range: {:?} x {:.4} {:+.4} m (residual sigma: euclidean {:.4} m, calibrated {:.4} m, \
             depth calibrated {:.4} m)",
            r.kind,
            r.scale,
            r.offset_m,
            r.sigma_euclidean_raw_m,
            r.sigma_euclidean_m,
            r.sigma_depth_m
        );
        let c = &self.correlation;
        let bins: Vec<String> = c
            .bins
            .iter()
            .map(|(lag, range, _, bearing, _)| format!("{lag}- s {range:.2}/{bearing:.2}"))
            .collect();
        let _ = writeln!(
            out,
            "persisting errors: {:.0} % of each landmark's range variance and {:.0} % of the \
             bearing variance, shared by all landmarks, time constant {:.1} s (correlation, \
             range of one landmark / bearing of two, by lag: {})",
            100.0 * c.range_share,
            100.0 * c.bearing_share,
            c.time_constant_s,
            bins.join(", ")
        );
        let m = &self.remaining;
        let _ = writeln!(
            out,
            "not modelled: map offsets implied by the scans median {:.3} m, largest {:.3} m \
             (landmark {}); scans {:+.3} s early; truth heading {:+.4} rad off the direction \
             of travel ({} straight windows)",
            m.map_offset_median_m,
            m.map_offset_max.0,
            m.map_offset_max.1,
            m.scan_time_offset_s,
            m.truth_heading_offset_rad,
            m.straight_windows,
        );
        let i = &self.inflation;
        let cn = &self.correlated;
        let _ = writeln!(
            out,
            "consistency: Q x {:.3}, R x {:.3} -> v_var {:.3e}, om_var {:.3e}, correlated \
             range {:.4} m, bearing {:.4} rad; odometry scale walk {}; tuning part NEES {:.2}, \
             NIS {}, joint cost {:.3}",
            i.process,
            i.measurement,
            self.tuned.v_var,
            self.tuned.om_var,
            cn.range_std_m,
            cn.common_bearing_std_rad,
            i.scale_walk_std.map_or_else(
                || "- (no scale state)".to_owned(),
                |w| format!("{w}/sqrt(s)")
            ),
            self.tuning.nees_mean,
            self.tuning
                .nis_mean
                .map_or_else(|| "-".to_owned(), |v| format!("{v:.3}")),
            i.joint_cost,
        );
    }

    fn landmark_table(&self, out: &mut String) {
        let _ = writeln!(
            out,
            "landmark   obs  range bias  sigma_r (MAD)     out %  bearing bias  sigma_b (MAD)        out %"
        );
        for l in &self.landmarks {
            let _ = writeln!(
                out,
                "{:>8} {:>5}  {:>+9.3} m {:>7.3} ({:.3}) m {:>5.1}  {:>+9.4} rad {:>7.4} ({:.4}) rad {:>5.1}{}",
                l.landmark,
                l.observations,
                l.range_bias_m,
                l.range_var_m2.sqrt(),
                l.range_sigma_mad_m,
                100.0 * l.range_outlier_fraction,
                l.bearing_bias_rad,
                l.bearing_var_rad2.sqrt(),
                l.bearing_sigma_mad_rad,
                100.0 * l.bearing_outlier_fraction,
                if l.pooled { "  (pooled)" } else { "" }
            );
        }
    }
}

/// The before/after rows, each with what its NEES and NIS mean together when they disagree.
fn score_table(out: &mut String, rows: [(&str, &Score); 2]) {
    let _ = writeln!(
        out,
        "{:<8} {:>7} {:>7} {:>7} {:>7} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7} {:>6}",
        "",
        "rmse_x",
        "rmse_y",
        "rmse_h",
        "NEES",
        "NIS",
        "NISall",
        "3s_x",
        "3s_y",
        "3s_h",
        "gated",
        "inflated",
        "reinit"
    );
    for (name, s) in rows {
        let opt = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.2}"));
        let _ = writeln!(
            out,
            "{:<8} {:>7.3} {:>7.3} {:>7.3} {:>7.2} {:>6} {:>6} {:>6.3} {:>6.3} {:>6.3} {:>6} {:>7} {:>6}",
            name,
            s.rmse_x_m,
            s.rmse_y_m,
            s.rmse_heading_rad,
            s.nees_mean,
            opt(s.nis_mean),
            opt(s.nis_mean_all),
            s.within_3sigma_x,
            s.within_3sigma_y,
            s.within_3sigma_heading,
            s.gated,
            s.inflated,
            s.reinitialisations
        );
    }
    for (name, s) in rows {
        if let Some(meaning) = what_disagreement_means(Some(s.nees_mean), s.nis_verdict.as_ref()) {
            let _ = writeln!(out, "{name}: {meaning}");
        }
    }
}
