//! The gallery of worlds (issue 30): every scenario in `scenarios/` is named by `bikeloop
//! scenario list`, printed by `scenario print NAME`, passes `bikeloop check` and is drawn by
//! `plan --svg`; and each new world runs in process to the outcome its opening comment
//! documents. What a world stresses is shown to matter by running it without the stress
//! too (the walls, the short lidar, the friction patches, the fault): a world whose stress
//! did nothing would fail here.

use std::path::Path;

use crate::harness::{bikeloop_in, repo_root};

/// The worlds issue 30 added; each has a test below.
const NEW_WORLDS: [&str; 5] = ["warehouse", "sparse", "long-loop", "grip", "dense-grid"];

fn scenario_text(name: &str) -> String {
    std::fs::read_to_string(repo_root().join("scenarios").join(format!("{name}.toml")))
        .unwrap_or_else(|e| panic!("read scenarios/{name}.toml: {e}"))
}

/// The world `name` with `edit` made to its parsed document.
fn edited(name: &str, edit: impl FnOnce(&mut toml::Table)) -> String {
    let mut table: toml::Table = scenario_text(name).parse().expect("the world parses");
    edit(&mut table);
    toml::to_string(&table).expect("serialise")
}

/// The table at `path` (`["sim", "lidar"]` is `[sim.lidar]`) of a scenario document.
fn table<'a>(document: &'a mut toml::Table, path: &[&str]) -> &'a mut toml::Table {
    path.iter().fold(document, |table, key| {
        table
            .get_mut(*key)
            .and_then(toml::Value::as_table_mut)
            .unwrap_or_else(|| panic!("no [{}]", path.join(".")))
    })
}

/// Runs `text` in process (no recording) in `dir` as `tag.toml`; exit 0 (completed) expected.
fn run(dir: &Path, tag: &str, text: &str) -> serde_json::Value {
    let file = format!("{tag}.toml");
    std::fs::write(dir.join(&file), text).expect("write the scenario");
    let out = format!("out-{tag}");
    let run = bikeloop_in(
        dir,
        &[
            "run",
            &file,
            "--in-process",
            "--no-record",
            "--format",
            "json",
            "--out",
            &out,
        ],
    );
    run.expect_code(0);
    run.json()
}

fn f(summary: &serde_json::Value, pointer: &str) -> f64 {
    summary
        .pointer(pointer)
        .and_then(serde_json::Value::as_f64)
        .unwrap_or_else(|| panic!("{pointer} missing in {summary}"))
}

/// The EKF's position RMSE [m].
fn position_rmse(summary: &serde_json::Value) -> f64 {
    f(summary, "/estimator/rmse_x_m").hypot(f(summary, "/estimator/rmse_y_m"))
}

/// Panics unless the run reached all `n` waypoints.
fn expect_completed(summary: &serde_json::Value, n: u64) {
    assert_eq!(summary["end_reason"], "completed", "{summary}");
    assert_eq!(summary["waypoints_reached"], n, "{summary}");
}

#[test]
fn every_file_in_scenarios_is_listed_printed_checked_and_drawn() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut files: Vec<String> = std::fs::read_dir(repo_root().join("scenarios"))
        .expect("scenarios/")
        .filter_map(|entry| {
            let name = entry.ok()?.file_name().into_string().ok()?;
            name.strip_suffix(".toml").map(str::to_owned)
        })
        .collect();
    files.sort();
    let listed = bikeloop_in(dir.path(), &["scenario", "list", "--format", "json"]);
    listed.expect_code(0);
    let mut names: Vec<String> = listed
        .json()
        .as_array()
        .expect("a list")
        .iter()
        .map(|entry| entry["name"].as_str().expect("name").to_owned())
        .collect();
    names.sort();
    assert_eq!(
        names, files,
        "`scenario list` must name every file in scenarios/"
    );
    for world in NEW_WORLDS {
        assert!(files.iter().any(|f| f == world), "scenarios/{world}.toml");
        // Its opening comment documents it (before the first key).
        let text = scenario_text(world);
        let header = &text[..text.find("\nname = ").expect("a name key")];
        for section in ["What it exercises", "What to look at", "Expected outcome"] {
            assert!(
                header.contains(&format!("# {section}")),
                "{world}.toml: `# {section}`"
            );
        }
    }
    let table = bikeloop_in(dir.path(), &["scenario", "list"]);
    table
        .expect_code(0)
        .expect_stdout("warehouse")
        .expect_stdout("Sparse landmarks:");
    let mut paths = Vec::new();
    for name in &files {
        let printed = bikeloop_in(dir.path(), &["scenario", "print", name]);
        printed.expect_code(0);
        assert_eq!(printed.stdout, scenario_text(name), "scenario print {name}");
        paths.push(repo_root().join("scenarios").join(format!("{name}.toml")));
    }
    let mut check = vec!["check".to_owned()];
    check.extend(paths.iter().map(|p| p.display().to_string()));
    let check_args: Vec<&str> = check.iter().map(String::as_str).collect();
    bikeloop_in(dir.path(), &check_args).expect_code(0);
    bikeloop_in(dir.path(), &["scenario", "print", "nope"])
        .expect_code(2)
        .expect_stderr("warehouse");
}

#[test]
fn plan_svg_draws_the_world_and_refuses_to_overwrite_without_force() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = repo_root().join("scenarios/warehouse.toml");
    let file = file.display().to_string();
    let run = bikeloop_in(dir.path(), &["plan", &file, "--svg", "w.svg"]);
    run.expect_code(0)
        .expect_stdout("posts in lidar view along the path")
        .expect_stdout("with the walls taken away");
    let svg = std::fs::read_to_string(dir.path().join("w.svg")).expect("w.svg");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // 20 posts labelled, 7 walls, 8 numbered waypoints, a legend and a scale.
    assert!(svg.contains(">L20</text>") && !svg.contains(">L21</text>"));
    assert_eq!(
        svg.matches("fill=\"#5a5a5a\"").count(),
        7 + 1,
        "7 walls and the legend's"
    );
    assert!(svg.contains("paint-order=\"stroke\">8</text>") && !svg.contains(">9</text>"));
    assert!(svg.contains("19.0 without walls") && svg.contains(">Scale</text>"));
    let again = bikeloop_in(dir.path(), &["plan", &file, "--svg", "w.svg"]);
    again.expect_code(2).expect_stderr("--force");
    bikeloop_in(dir.path(), &["plan", &file, "--svg", "w.svg", "--force"]).expect_code(0);
    assert!(!dir.path().join("w.svg.tmp").exists());
}

#[test]
fn warehouse_racks_hide_posts_and_the_robot_keeps_to_the_aisles() {
    let dir = tempfile::tempdir().expect("tempdir");
    let hall = run(dir.path(), "warehouse", &scenario_text("warehouse"));
    expect_completed(&hall, 8);
    assert!(position_rmse(&hall) < 0.1, "{hall}");
    assert!(f(&hall, "/controller/cte_max_m") < 0.5, "{hall}");
    assert_eq!(hall["reinitialisations"], 0);
    let open = run(
        dir.path(),
        "open-hall",
        &edited("warehouse", |t| {
            table(t, &["sim"]).remove("walls").expect("the walls");
        }),
    );
    expect_completed(&open, 8);
    let (with, without) = (
        f(&hall, "/estimator/updates"),
        f(&open, "/estimator/updates"),
    );
    assert!(
        without > 1.5 * with,
        "walls must hide posts: {with} vs {without} observations"
    );
}

#[test]
fn sparse_dead_reckons_between_clusters_and_completes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sparse = run(dir.path(), "sparse", &scenario_text("sparse"));
    expect_completed(&sparse, 4);
    let max_error = f(&sparse, "/estimator/max_position_error_m");
    assert!((2.0..15.0).contains(&max_error), "dark stretches: {sparse}");
    let far_lidar = run(
        dir.path(),
        "sparse-50m",
        &edited("sparse", |t| {
            let lidar = table(t, &["sim", "lidar"]);
            lidar.insert("max_range_m".into(), toml::Value::Float(50.0));
        }),
    );
    expect_completed(&far_lidar, 4);
    assert!(
        f(&far_lidar, "/estimator/max_position_error_m") < 1.0,
        "{far_lidar}"
    );
}

#[test]
fn long_loop_stays_consistent_for_ten_minutes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let summary = run(dir.path(), "long-loop", &scenario_text("long-loop"));
    expect_completed(&summary, 24);
    assert!(f(&summary, "/sim_time_s") > 600.0, "{summary}");
    assert!(position_rmse(&summary) < 0.1, "{summary}");
    let nees = f(&summary, "/estimator/nees_mean");
    assert!((2.0..4.0).contains(&nees), "NEES {nees}");
    assert_eq!(summary["reinitialisations"], 0);
    assert_eq!(summary["replans"], 0);
    let passages = summary["waypoints"].as_array().expect("waypoints");
    assert_eq!(passages.len(), 24);
    for passage in passages {
        assert!(f(passage, "/position_error_m") < 0.5, "{passage}");
    }
}

#[test]
fn grip_slides_on_the_ice_band_and_recovers() {
    let dir = tempfile::tempdir().expect("tempdir");
    let icy = run(dir.path(), "grip", &scenario_text("grip"));
    expect_completed(&icy, 7);
    assert!(f(&icy, "/slip/time_on_low_friction_s") > 10.0, "{icy}");
    let rear_slip_deg = f(&icy, "/slip/max_abs_slip_angle_rad/1").to_degrees();
    assert!(
        rear_slip_deg > 30.0,
        "the rear must step out: {rear_slip_deg} deg"
    );
    let cte_max = f(&icy, "/controller/cte_max_m");
    assert!((1.0..8.0).contains(&cte_max), "{icy}");
    assert!(f(&icy, "/estimator/max_position_error_m") < 1.5, "{icy}");
    let dry = run(
        dir.path(),
        "dry",
        &edited("grip", |t| {
            let friction = table(t, &["sim", "friction"]);
            friction.remove("patches").expect("the patches");
        }),
    );
    expect_completed(&dry, 7);
    assert!(f(&dry, "/controller/cte_max_m") < 1.0, "{dry}");
    assert!(f(&dry, "/slip/max_abs_slip_angle_rad/1").to_degrees() < 30.0);
}

#[test]
fn dense_grid_ghosts_barely_move_the_estimate() {
    let dir = tempfile::tempdir().expect("tempdir");
    let ghosts = run(dir.path(), "dense-grid", &scenario_text("dense-grid"));
    expect_completed(&ghosts, 9);
    let fault = &ghosts["faults"][0];
    assert_eq!(fault["kind"], "ghost");
    assert!(f(fault, "/effects/spurious_added") > 500.0, "{fault}");
    let clean = run(
        dir.path(),
        "no-ghosts",
        &edited("dense-grid", |t| {
            t.remove("faults").expect("the fault");
        }),
    );
    expect_completed(&clean, 9);
    let (with, without) = (position_rmse(&ghosts), position_rmse(&clean));
    assert!(
        with < 0.1 && (with - without).abs() < 0.02,
        "{with} vs {without}"
    );
    let hard = run(
        dir.path(),
        "hard-gate",
        &edited("dense-grid", |t| {
            let estimator = table(t, &["estimator"]);
            estimator.insert("gate".into(), toml::Value::Float(0.99));
        }),
    );
    expect_completed(&hard, 9);
    assert!(f(&hard, "/estimator/gated") > 500.0, "{hard}");
}
