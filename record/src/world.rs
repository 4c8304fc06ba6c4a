//! The static 2D world of a run and how it is drawn: landmarks, walls, friction patches
//! coloured by μ (and the patches of timed `patch` faults), a grid with a scale bar, and a
//! legend of the colours every recorder draws with ([`PALETTE`], the one place they are
//! chosen). [`mission_bounds`] frames the world the layout opens on.

use geometry::{Point as WorldPoint, Pose};
use rerun::{Color, LineStrips2D, Points2D, RecordingStream};
use runtime::scenario::Scenario;

use super::columns::point;

/// What the world view draws, and in which colour: (what, RGBA).
pub const PALETTE: [(&str, [u8; 4]); 12] = [
    ("truth", TRUTH),
    ("estimate", ESTIMATE),
    ("estimate − truth", ERROR),
    ("dead reckoning", DEAD_RECKONING),
    ("landmark", LANDMARK),
    ("waypoint", WAYPOINT),
    ("carrot", CARROT),
    ("accepted observation", ACCEPTED),
    ("inflated (soft gate)", INFLATED),
    ("gated observation", GATED),
    ("refused observation", INVALID),
    ("fault", FAULT),
];

/// The true pose and its trail.
pub const TRUTH: [u8; 4] = [235, 235, 235, 255];
/// The estimate and its trail.
pub const ESTIMATE: [u8; 4] = [70, 150, 255, 255];
/// The segment from the true to the estimated position.
pub const ERROR: [u8; 4] = [255, 70, 70, 255];
/// Dead reckoning: dim, it is the foil, not the subject.
pub const DEAD_RECKONING: [u8; 4] = [150, 105, 60, 150];
/// Landmark posts.
pub const LANDMARK: [u8; 4] = [250, 190, 0, 255];
/// Waypoints and their headings.
pub const WAYPOINT: [u8; 4] = [220, 40, 140, 255];
/// The controller's carrot.
pub const CARROT: [u8; 4] = [255, 140, 0, 255];
/// Observations the EKF fused as they were.
pub const ACCEPTED: [u8; 4] = [40, 190, 70, 255];
/// Observations the soft gate fused with an inflated covariance.
pub const INFLATED: [u8; 4] = [0, 215, 215, 255];
/// Observations the gate rejected.
pub const GATED: [u8; 4] = [255, 90, 40, 255];
/// Observations the EKF refused as invalid.
pub const INVALID: [u8; 4] = [160, 60, 200, 255];
/// Fault marks: windows on the plots, the stretches and jumps in the world.
pub const FAULT: [u8; 4] = [200, 120, 255, 255];

/// `colour` as the SDK's colour.
pub fn colour([r, g, b, a]: [u8; 4]) -> Color {
    Color::from_unmultiplied_rgba(r, g, b, a)
}

/// `colour` with its alpha replaced.
pub fn faded([r, g, b, _]: [u8; 4], alpha: u8) -> Color {
    Color::from_unmultiplied_rgba(r, g, b, alpha)
}

/// `[x_min, x_max, y_min, y_max]` around the mission: the start, the waypoints and the
/// landmarks, with a margin (dead reckoning may drift beyond: it is not what a reviewer
/// looks at first).
pub fn mission_bounds(scenario: &Scenario) -> [f64; 4] {
    let start = scenario.mission.start.to_pose();
    let points = std::iter::once((start.x, start.y))
        .chain(scenario.mission.waypoints.iter().map(|w| {
            let p = w.to_pose();
            (p.x, p.y)
        }))
        .chain(scenario.sim.landmarks.iter().map(|l| (l.x, l.y)));
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for (x, y) in points {
        b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
    }
    let margin = 0.08 * (b[1] - b[0]).max(b[3] - b[2]) + 5.0;
    [b[0] - margin, b[1] + margin, b[2] - margin, b[3] + margin]
}

/// The static world of `scenario`: landmarks with labels, walls, friction patches coloured
/// by μ, the patches of its timed `patch` faults, the grid, the scale bar and the legend.
pub fn log_world(rec: &RecordingStream, scenario: &Scenario) -> anyhow::Result<()> {
    let landmarks = &scenario.sim.landmarks;
    rec.log_static(
        "world/landmarks",
        &Points2D::new(landmarks.iter().map(|l| point(l.x, l.y)))
            .with_radii(landmarks.iter().map(|l| l.radius_m.max(0.2) as f32))
            .with_colors([colour(LANDMARK)])
            .with_labels((1..=landmarks.len()).map(|j| format!("L{j}"))),
    )?;
    let walls: Vec<Vec<[f32; 2]>> = scenario
        .sim
        .walls
        .iter()
        .map(|w| rectangle(w.centre_m, w.half_extents_m, w.angle_deg.to_radians()))
        .collect();
    if !walls.is_empty() {
        rec.log_static(
            "world/walls",
            &LineStrips2D::new(walls)
                .with_colors([Color::from_rgb(90, 90, 90)])
                .with_radii([0.15]),
        )?;
    }
    log_friction(rec, scenario)?;
    let bounds = mission_bounds(scenario);
    log_grid(rec, bounds)?;
    log_legend(rec, bounds)
}

/// The floor's friction patches, and those of timed `patch` faults with their window.
fn log_friction(rec: &RecordingStream, scenario: &Scenario) -> anyhow::Result<()> {
    let field = sim::FrictionField::from_config(&scenario.sim.friction);
    let mut outlines = Vec::new();
    let mut colours = Vec::new();
    let mut labels = Vec::new();
    for patch in field.patches() {
        outlines.push(match patch {
            sim::FrictionPatch::Rectangle {
                centre,
                half_extents_m,
                angle_rad,
                ..
            } => rectangle([centre.x, centre.y], *half_extents_m, *angle_rad),
            sim::FrictionPatch::Polygon { vertices, .. } => vertices
                .iter()
                .chain(vertices.first())
                .map(|v| point(v.x, v.y))
                .collect(),
        });
        colours.push(mu_colour(patch.mu()));
        labels.push(format!("μ {:.2}", patch.mu()));
    }
    for (index, fault) in scenario.faults.faults.iter().enumerate() {
        if let faults::FaultKind::Patch {
            x_m,
            y_m,
            half_x_m,
            half_y_m,
            mu,
        } = fault.kind
        {
            outlines.push(rectangle([x_m, y_m], [half_x_m, half_y_m], 0.0));
            colours.push(mu_colour(mu));
            labels.push(format!(
                "fault {index}: μ {mu:.2}, {:.0}..{:.0} s",
                fault.start_s, fault.end_s
            ));
        }
    }
    if !outlines.is_empty() {
        rec.log_static(
            "world/friction",
            &LineStrips2D::new(outlines)
                .with_colors(colours)
                .with_radii([0.25])
                .with_labels(labels),
        )?;
    }
    Ok(())
}

/// A dim grid over `bounds`, every "round" number of metres, and a scale bar of one cell.
fn log_grid(rec: &RecordingStream, [x0, x1, y0, y1]: [f64; 4]) -> anyhow::Result<()> {
    let step = grid_step((x1 - x0).max(y1 - y0));
    let first = |from: f64| (from / step).ceil() * step;
    let mut lines = Vec::new();
    let mut x = first(x0);
    while x <= x1 {
        lines.push(vec![point(x, y0), point(x, y1)]);
        x += step;
    }
    let mut y = first(y0);
    while y <= y1 {
        lines.push(vec![point(x0, y), point(x1, y)]);
        y += step;
    }
    rec.log_static(
        "world/grid",
        &LineStrips2D::new(lines)
            .with_colors([Color::from_unmultiplied_rgba(120, 120, 120, 60)])
            .with_radii([0.04]),
    )?;
    // At the bottom left (the 2D view draws y downwards).
    let (bar_x, bar_y) = (x0 + 0.03 * (x1 - x0), y1 - 0.03 * (y1 - y0));
    rec.log_static(
        "world/scale",
        &LineStrips2D::new([vec![point(bar_x, bar_y), point(bar_x + step, bar_y)]])
            .with_colors([colour(TRUTH)])
            .with_radii([0.3])
            .with_labels([format!("{step:.0} m")]),
    )?;
    Ok(())
}

/// The grid's cell: 1, 2 or 5 times a power of ten, about a tenth of `span_m`.
fn grid_step(span_m: f64) -> f64 {
    let rough = (span_m / 10.0).max(1e-3);
    let power = 10_f64.powf(rough.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|s| *s >= rough)
        .unwrap_or(10.0 * power)
}

/// The colours of [`PALETTE`] as labelled points, one under the other at the top left (the
/// 2D view draws y downwards: the top is the lowest y).
fn log_legend(rec: &RecordingStream, [x0, x1, y0, y1]: [f64; 4]) -> anyhow::Result<()> {
    let spacing = 0.045 * (y1 - y0);
    let x = x0 + 0.03 * (x1 - x0);
    let rows = PALETTE
        .iter()
        .enumerate()
        .map(|(k, _)| point(x, y0 + spacing * (k as f64 + 1.5)));
    rec.log_static(
        "world/legend",
        &Points2D::new(rows)
            .with_radii([(0.15 * spacing) as f32])
            .with_colors(PALETTE.iter().map(|(_, c)| colour(*c)))
            .with_labels(PALETTE.iter().map(|(what, _)| *what)),
    )?;
    Ok(())
}

/// Blue for ice, through grey, to brown for grip.
fn mu_colour(mu: f64) -> Color {
    let g = (mu / 1.0).clamp(0.0, 1.0);
    Color::from_rgb(
        (60.0 + 110.0 * g) as u8,
        (140.0 - 20.0 * g) as u8,
        (230.0 - 180.0 * g) as u8,
    )
}

/// A closed rectangle around `centre` with half sizes `half`, turned by `angle_rad`.
fn rectangle(centre: [f64; 2], half: [f64; 2], angle_rad: f64) -> Vec<[f32; 2]> {
    let pose = Pose::new(centre[0], centre[1], angle_rad);
    let [hx, hy] = half;
    [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy), (hx, hy)]
        .iter()
        .map(|&(x, y)| {
            let p = pose.transform_point(WorldPoint::new(x, y));
            point(p.x, p.y)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_step_is_a_round_tenth_of_the_span() {
        assert_eq!(grid_step(100.0), 10.0);
        assert_eq!(grid_step(180.0), 20.0);
        assert_eq!(grid_step(400.0), 50.0);
        assert_eq!(grid_step(7.0), 1.0);
    }
}
