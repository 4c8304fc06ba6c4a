//! What a run's recording says it is: its name (scenario, seed and faults, as the viewer's
//! list of recordings shows it) and its properties (`/__properties/scenario` when it
//! starts; `/__properties/summary`, the summary's figures, when it ends), which the viewer
//! shows in the recording's info and a reader gets with `rerun.experimental.RrdReader`.

use rerun::components::{Scalar, Text};
use rerun::{AnyValues, RecordingStream};
use runtime::scenario::Scenario;
use runtime::scoring::MissionOutcome;

/// The scenario's faults as `--fault` SPECs.
fn specs(scenario: &Scenario) -> Vec<String> {
    scenario
        .faults
        .faults
        .iter()
        .map(ToString::to_string)
        .collect()
}

/// The recording's name: `bikeloop <scenario> · seed <n> · <faults or "fault-free">`.
pub fn name(scenario: &Scenario) -> String {
    let faults = specs(scenario);
    let faults = if faults.is_empty() {
        "fault-free".to_owned()
    } else {
        faults.join(", ")
    };
    format!(
        "bikeloop {} · seed {} · {faults}",
        scenario.name, scenario.seed
    )
}

/// The name and the scenario's properties: its name, seed, fault specs and the bikeloop
/// version that ran it.
pub fn send_scenario(rec: &RecordingStream, scenario: &Scenario) -> anyhow::Result<()> {
    rec.send_recording_name(name(scenario))?;
    let faults = specs(scenario);
    rec.send_property(
        "scenario",
        &AnyValues::default()
            .with_component::<Text>("name", [scenario.name.as_str()])
            .with_component::<Scalar>("seed", [scenario.seed as f64])
            .with_component::<Text>("faults", faults.iter().map(String::as_str))
            .with_component::<Text>("bikeloop_version", [env!("CARGO_PKG_VERSION")]),
    )?;
    Ok(())
}

/// The summary's figures, once the run ended.
pub fn send_summary(rec: &RecordingStream, outcome: &MissionOutcome) -> anyhow::Result<()> {
    let e = &outcome.estimator;
    let c = &outcome.controller;
    let figures = [
        ("sim_time_s", outcome.sim_time_s),
        ("waypoints_reached", outcome.waypoints_reached as f64),
        ("waypoints_total", outcome.waypoints_total as f64),
        ("rmse_x_m", e.rmse_x_m),
        ("rmse_y_m", e.rmse_y_m),
        ("rmse_heading_rad", e.rmse_heading_rad),
        ("max_position_error_m", e.max_position_error_m),
        ("nees_mean", e.nees_mean),
        ("nis_mean", e.nis_mean),
        ("inflated", e.inflated as f64),
        ("gated", e.gated as f64),
        ("cte_rms_m", c.cte_rms_m),
        ("cte_max_m", c.cte_max_m),
        ("reinitialisations", outcome.reinitialisations as f64),
        ("replans", outcome.replans as f64),
    ];
    let mut values = AnyValues::default()
        .with_component::<Text>("end_reason", [format!("{:?}", outcome.end_reason)])
        .with_component::<Text>("trajectory_hash", [outcome.trajectory_hash.as_str()]);
    for (field, value) in figures {
        values = values.with_component::<Scalar>(field, [value]);
    }
    rec.send_property("summary", &values)?;
    Ok(())
}
