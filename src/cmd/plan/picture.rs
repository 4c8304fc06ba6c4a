//! [`world_svg`]: the mission's world as an SVG picture (`bikeloop plan --svg FILE`), to see
//! a scenario without a viewer: the friction patches shaded by μ, the walls, the landmark
//! posts, the planned Dubins path coloured by how many posts the lidar sees from it
//! ([`PathView`]), the waypoints with their numbers and headings, the start, the lidar's
//! range around the start, a metre grid, a scale bar and a legend with the view and
//! clearance figures. Plain SVG text (no fonts or libraries needed); the caller writes it.
//!
//! World x runs right and y up; one scale for both axes, so angles and distances look true.

use geometry::{Point, Pose};

use super::svg::{Svg, TextStyle};
use super::view::PathView;
use runtime::scenario::Scenario;

/// Largest plot area [px]; the world is scaled to fit it.
const PLOT_MAX_W: f64 = 760.0;
const PLOT_MAX_H: f64 = 640.0;
const LEFT: f64 = 64.0;
const TOP: f64 = 70.0;
const BOTTOM: f64 = 50.0;
const LEGEND_W: f64 = 330.0;
/// Smallest drawn radius of a post and of a waypoint's circle [px].
const MIN_POST_PX: f64 = 3.0;
const MIN_WAYPOINT_PX: f64 = 6.0;
/// Posts are labelled L1, L2, ... up to this many.
const MAX_LABELLED_POSTS: usize = 60;

/// The path's colour by the posts in view (0, 1, 2 or 3, 4 or more) and the legend's names.
const VIEW_CLASSES: [(&str, &str); 4] = [
    ("#d62728", "no post"),
    ("#f39c12", "one post"),
    ("#8fd175", "two or three"),
    ("#1b7f3b", "four or more"),
];

/// The view class of `k` posts in view (an index into [`VIEW_CLASSES`]).
fn view_class(k: usize) -> usize {
    match k {
        0 => 0,
        1 => 1,
        2 | 3 => 2,
        _ => 3,
    }
}
const WAYPOINT: &str = "#6a3d9a";
const POST: &str = "#1a1a1a";
const WALL: &str = "#5a5a5a";

/// The picture of `scenario`'s world with its planned path (sampled and looked along in `view`).
pub fn world_svg(scenario: &Scenario, path_length_m: f64, view: &PathView) -> String {
    let frame = Frame::fit(&world_points(scenario, view));
    let legend = legend_lines(scenario, view, &frame);
    let width = LEFT + frame.plot_w + LEGEND_W;
    let legend_h = 80.0 + 20.0 * legend.len() as f64;
    let height = (TOP + frame.plot_h + BOTTOM).max(TOP + legend_h);
    let mut svg = Svg::new(width, height);
    title(&mut svg, scenario, path_length_m);
    grid(&mut svg, &frame);
    svg.begin_clip(LEFT, TOP, frame.plot_w, frame.plot_h);
    patches(&mut svg, scenario, &frame);
    walls(&mut svg, scenario, &frame);
    lidar_range(&mut svg, scenario, &frame);
    path(&mut svg, view, &frame);
    posts(&mut svg, scenario, &frame);
    waypoints(&mut svg, scenario, &frame);
    patch_labels(&mut svg, scenario, &frame);
    svg.end_clip();
    let legend_x = LEFT + frame.plot_w + 24.0;
    let legend_end = draw_legend(&mut svg, &legend, legend_x);
    scale_bar(&mut svg, &frame, legend_x, legend_end + 10.0);
    svg.finish()
}

/// The world-to-picture transform.
struct Frame {
    min_x: f64,
    max_y: f64,
    /// Pixels per metre.
    scale: f64,
    plot_w: f64,
    plot_h: f64,
    /// The world rectangle shown [m]: min x, min y, max x, max y.
    bounds: [f64; 4],
}

impl Frame {
    /// Fits every point, with a margin, into the plot area.
    fn fit(points: &[Point]) -> Self {
        let (mut lo_x, mut lo_y, mut hi_x, mut hi_y) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in points.iter().filter(|p| p.is_finite()) {
            (lo_x, lo_y, hi_x, hi_y) = (lo_x.min(p.x), lo_y.min(p.y), hi_x.max(p.x), hi_y.max(p.y));
        }
        if lo_x > hi_x {
            (lo_x, lo_y, hi_x, hi_y) = (-1.0, -1.0, 1.0, 1.0);
        }
        let pad = 0.04 * (hi_x - lo_x).max(hi_y - lo_y) + 2.0;
        let (lo_x, lo_y, hi_x, hi_y) = (lo_x - pad, lo_y - pad, hi_x + pad, hi_y + pad);
        let scale = (PLOT_MAX_W / (hi_x - lo_x)).min(PLOT_MAX_H / (hi_y - lo_y));
        Self {
            min_x: lo_x,
            max_y: hi_y,
            scale,
            plot_w: (hi_x - lo_x) * scale,
            plot_h: (hi_y - lo_y) * scale,
            bounds: [lo_x, lo_y, hi_x, hi_y],
        }
    }

    /// The pixel position of a world point.
    fn px(&self, p: Point) -> (f64, f64) {
        (
            LEFT + (p.x - self.min_x) * self.scale,
            TOP + (self.max_y - p.y) * self.scale,
        )
    }
}

/// Everything the picture must show, for the frame.
fn world_points(scenario: &Scenario, view: &PathView) -> Vec<Point> {
    let sim = &scenario.sim;
    let mut points: Vec<Point> = view.poses.iter().map(|p| p.position()).collect();
    points.push(scenario.mission.start.to_pose().position());
    points.extend(
        scenario
            .mission
            .waypoint_poses()
            .iter()
            .map(|p| p.position()),
    );
    points.extend(sim.landmarks.iter().map(|l| l.centre()));
    points.extend(sim.walls.iter().flat_map(|w| w.corners()));
    points.extend(
        sim::FrictionField::from_config(&sim.friction)
            .patches()
            .iter()
            .flat_map(|p| p.outline()),
    );
    points
}

fn title(svg: &mut Svg, scenario: &Scenario, path_length_m: f64) {
    let mission = &scenario.mission;
    svg.text(
        LEFT,
        26.0,
        LABEL.sized(17.0).bold(),
        "start",
        &scenario.name,
    );
    let line = format!(
        "{} waypoints; planned path {:.0} m, about {:.0} s at {} m/s; turn radius {} m; {} posts, lidar range {} m",
        mission.waypoints.len(),
        path_length_m,
        path_length_m / mission.speed,
        mission.speed,
        scenario.planner.turn_radius,
        scenario.sim.landmarks.len(),
        scenario.sim.lidar.max_range_m,
    );
    svg.text(LEFT, 48.0, LABEL.sized(12.0), "start", &line);
}

/// A light grid every "nice" number of metres, labelled along the bottom and the left.
fn grid(svg: &mut Svg, frame: &Frame) {
    let [lo_x, lo_y, hi_x, hi_y] = frame.bounds;
    let (span_x, span_y) = (hi_x - lo_x, hi_y - lo_y);
    let step = nice_step((span_x.max(span_y) / 8.0).min(span_x.min(span_y) / 4.0));
    let (bottom, right) = (TOP + frame.plot_h, LEFT + frame.plot_w);
    svg.rect(LEFT, TOP, frame.plot_w, frame.plot_h, "#fcfcfc", "#bbbbbb");
    let mut x = (lo_x / step).ceil() * step;
    while x <= hi_x {
        let (px, _) = frame.px(Point::new(x, 0.0));
        svg.line(px, TOP, px, bottom, "#e6e6e6", 1.0, None);
        svg.text(px, bottom + 16.0, AXIS, "middle", &metres(x));
        x += step;
    }
    let mut y = (lo_y / step).ceil() * step;
    while y <= hi_y {
        let (_, py) = frame.px(Point::new(0.0, y));
        svg.line(LEFT, py, right, py, "#e6e6e6", 1.0, None);
        svg.text(LEFT - 6.0, py + 4.0, AXIS, "end", &metres(y));
        y += step;
    }
    svg.text(right, bottom + 34.0, AXIS, "end", "x [m]");
    svg.text(LEFT - 6.0, TOP - 8.0, AXIS, "end", "y [m]");
}

/// Friction patches: shaded darker the less grip they give, labelled with their μ.
fn patches(svg: &mut Svg, scenario: &Scenario, frame: &Frame) {
    let floor_mu = scenario.sim.friction.default_mu;
    let field = sim::FrictionField::from_config(&scenario.sim.friction);
    for patch in field.patches() {
        let outline = patch.outline();
        let pixels: Vec<(f64, f64)> = outline.iter().map(|p| frame.px(*p)).collect();
        svg.polygon(&pixels, &mu_fill(patch.mu(), floor_mu), "#3c6fb4", 0.8);
    }
}

/// Each patch's μ, above its highest corner (drawn last, so the path does not cover it).
fn patch_labels(svg: &mut Svg, scenario: &Scenario, frame: &Frame) {
    let field = sim::FrictionField::from_config(&scenario.sim.friction);
    for patch in field.patches() {
        let outline = patch.outline();
        let Some(top) = outline.iter().max_by(|a, b| a.y.total_cmp(&b.y)) else {
            continue;
        };
        let (x, y) = frame.px(*top);
        svg.text(
            x,
            y - 4.0,
            PATCH_LABEL,
            "middle",
            &format!("μ {}", patch.mu()),
        );
    }
}

fn walls(svg: &mut Svg, scenario: &Scenario, frame: &Frame) {
    for wall in &scenario.sim.walls {
        let pixels: Vec<(f64, f64)> = wall.corners().iter().map(|p| frame.px(*p)).collect();
        svg.polygon(&pixels, WALL, WALL, 0.5);
    }
}

/// The lidar's range as a dashed circle around the start, when the world is wider than it.
fn lidar_range(svg: &mut Svg, scenario: &Scenario, frame: &Frame) {
    if shows_lidar_range(scenario, frame) {
        let (cx, cy) = frame.px(scenario.mission.start.to_pose().position());
        let r = scenario.sim.lidar.max_range_m * frame.scale;
        svg.circle(cx, cy, r, "none", "#8c8c8c", 1.0, Some("6 4"));
    }
}

/// Whether the lidar's range circle fits the world twice over (else it says nothing).
fn shows_lidar_range(scenario: &Scenario, frame: &Frame) -> bool {
    let [lo_x, lo_y, hi_x, hi_y] = frame.bounds;
    4.0 * scenario.sim.lidar.max_range_m < (hi_x - lo_x).max(hi_y - lo_y)
}

/// The planned path, one polyline per stretch with the same view class.
fn path(svg: &mut Svg, view: &PathView, frame: &Frame) {
    let class = view_class;
    let mut start = 0;
    while start + 1 < view.poses.len() {
        let c = class(view.posts_in_view[start]);
        let mut end = start + 1;
        while end + 1 < view.poses.len() && class(view.posts_in_view[end]) == c {
            end += 1;
        }
        let pixels: Vec<(f64, f64)> = view.poses[start..=end]
            .iter()
            .map(|p| frame.px(p.position()))
            .collect();
        svg.polyline(&pixels, VIEW_CLASSES[c].0, 3.0);
        start = end;
    }
}

fn posts(svg: &mut Svg, scenario: &Scenario, frame: &Frame) {
    let landmarks = &scenario.sim.landmarks;
    for (index, post) in landmarks.iter().enumerate() {
        let (cx, cy) = frame.px(post.centre());
        let r = (post.radius_m * frame.scale).max(MIN_POST_PX);
        svg.circle(cx, cy, r, POST, "#ffffff", 0.8, None);
        if landmarks.len() <= MAX_LABELLED_POSTS {
            let label = format!("L{}", index + 1);
            svg.text(cx + r + 2.0, cy - r - 1.0, POST_LABEL, "start", &label);
        }
    }
}

/// The start (a triangle along its heading) and each waypoint: its circle of
/// `mission.waypoint_radius`, its number and an arrow along its heading.
fn waypoints(svg: &mut Svg, scenario: &Scenario, frame: &Frame) {
    let start = scenario.mission.start.to_pose();
    let (sx, sy) = frame.px(start.position());
    svg.polygon(
        &arrow_head(sx, sy, start.heading, 13.0),
        WAYPOINT,
        "#ffffff",
        1.0,
    );
    svg.text(
        sx - 10.0,
        sy + 20.0,
        WAYPOINT_LABEL.sized(11.0),
        "middle",
        "start",
    );
    let r = (scenario.mission.waypoint_radius * frame.scale).max(MIN_WAYPOINT_PX);
    for (i, waypoint) in scenario.mission.waypoint_poses().iter().enumerate() {
        let (x, y) = frame.px(waypoint.position());
        svg.circle(x, y, r, "#ffffff", WAYPOINT, 2.0, None);
        heading_arrow(svg, *waypoint, frame, r + 16.0);
        let (lx, ly) = (x - r - 3.0, y - r - 2.0);
        svg.text(lx, ly, WAYPOINT_LABEL, "end", &(i + 1).to_string());
    }
}

fn heading_arrow(svg: &mut Svg, pose: Pose, frame: &Frame, length_px: f64) {
    let (x, y) = frame.px(pose.position());
    let (dx, dy) = (pose.heading.cos(), -pose.heading.sin());
    let (tx, ty) = (x + dx * length_px, y + dy * length_px);
    svg.line(x, y, tx, ty, WAYPOINT, 2.0, None);
    svg.polygon(
        &arrow_head(tx, ty, pose.heading, 8.0),
        WAYPOINT,
        WAYPOINT,
        0.5,
    );
}

/// A triangle with its tip at (x, y) [px] pointing along `heading_rad` (world frame).
fn arrow_head(x: f64, y: f64, heading_rad: f64, size_px: f64) -> Vec<(f64, f64)> {
    let (dx, dy) = (heading_rad.cos(), -heading_rad.sin());
    let (nx, ny) = (-dy, dx);
    let (bx, by) = (x - dx * size_px, y - dy * size_px);
    vec![
        (x, y),
        (bx + nx * 0.5 * size_px, by + ny * 0.5 * size_px),
        (bx - nx * 0.5 * size_px, by - ny * 0.5 * size_px),
    ]
}

/// Longest scale bar [px] (it sits in the legend).
const SCALE_BAR_MAX_PX: f64 = 200.0;

/// A bar of a nice length, at most [`SCALE_BAR_MAX_PX`] long, below the legend at (x, y).
fn scale_bar(svg: &mut Svg, frame: &Frame, x0: f64, y: f64) {
    // nice_step(x) is under 2.5 x.
    let length_m = nice_step(SCALE_BAR_MAX_PX / frame.scale / 2.5);
    let x1 = x0 + length_m * frame.scale;
    let y = y + 12.0;
    svg.line(x0, y, x1, y, "#111", 3.0, None);
    svg.line(x0, y - 5.0, x0, y + 3.0, "#111", 1.5, None);
    svg.line(x1, y - 5.0, x1, y + 3.0, "#111", 1.5, None);
    let label = format!("{} m", metres(length_m));
    svg.text(x1 + 8.0, y + 4.0, LABEL.bold(), "start", &label);
}

/// One line of the legend: a symbol and its text (or a heading without a symbol).
enum LegendLine {
    Heading(String),
    Line(&'static str, String),
    Item(Symbol, String),
    Text(String),
}

#[derive(Clone, Copy)]
enum Symbol {
    Waypoint,
    Start,
    Post,
    Wall,
    Patch(f64, f64),
    Range,
}

fn legend_lines(scenario: &Scenario, view: &PathView, frame: &Frame) -> Vec<LegendLine> {
    use LegendLine::*;
    let mut lines = vec![Heading("Planned path, by posts in lidar view".into())];
    let mut shares = [0.0; VIEW_CLASSES.len()];
    for &k in &view.posts_in_view {
        shares[view_class(k)] += 1.0 / view.posts_in_view.len().max(1) as f64;
    }
    for ((colour, name), share) in VIEW_CLASSES.iter().zip(shares) {
        lines.push(Line(
            colour,
            format!("{name}: {:.0}% of the path", 100.0 * share),
        ));
    }
    let figures = view.shares();
    lines.push(Text(format!(
        "longest stretch with fewer than two: {:.0} m",
        figures.longest_below_two_m
    )));
    lines.push(Text(match figures.mean_without_walls {
        Some(open) => format!(
            "posts in view: {:.1} on average, {open:.1} without walls",
            figures.mean
        ),
        None => format!("posts in view: {:.1} on average", figures.mean),
    }));
    lines.push(Heading("The world".into()));
    lines.push(Item(Symbol::Waypoint, "waypoint: number, heading".into()));
    lines.push(Item(Symbol::Start, "start".into()));
    lines.push(Item(Symbol::Post, "landmark post".into()));
    if !scenario.sim.walls.is_empty() {
        lines.push(Item(
            Symbol::Wall,
            "wall (hides posts from the lidar)".into(),
        ));
    }
    let floor = scenario.sim.friction.default_mu;
    let mut mus: Vec<f64> = scenario.sim.friction.patches.iter().map(|p| p.mu).collect();
    mus.sort_by(f64::total_cmp);
    mus.dedup();
    if !mus.is_empty() {
        for mu in mus {
            lines.push(Item(
                Symbol::Patch(mu, floor),
                format!("friction patch, μ {mu}"),
            ));
        }
        lines.push(Item(
            Symbol::Patch(floor, floor),
            format!("the floor elsewhere, μ {floor}"),
        ));
    }
    if shows_lidar_range(scenario, frame) {
        lines.push(Item(Symbol::Range, "lidar range around the start".into()));
    }
    lines.push(Heading("Clearance of the path".into()));
    lines.push(Text(match view.nearest_post {
        Some(n) => format!("nearest post: L{}, {:.1} m", n.index + 1, n.distance_m),
        None => "no posts".into(),
    }));
    if let Some(n) = view.nearest_wall {
        lines.push(Text(format!(
            "nearest wall: sim.walls[{}], {:.1} m",
            n.index, n.distance_m
        )));
    }
    if !scenario.faults.is_empty() {
        lines.push(Heading("Faults".into()));
        for fault in &scenario.faults.faults {
            lines.push(Text(fault.to_string()));
        }
    }
    lines.push(Heading("Scale".into()));
    lines
}

/// Draws the legend's lines from the top of the plot; returns the y of its last line.
fn draw_legend(svg: &mut Svg, lines: &[LegendLine], x0: f64) -> f64 {
    let mut y = TOP + 6.0;
    for (i, line) in lines.iter().enumerate() {
        if i > 0 {
            y += 20.0;
        }
        let text_x = x0 + 34.0;
        match line {
            LegendLine::Heading(text) => {
                y += 6.0;
                svg.text(x0, y, LABEL.sized(12.0).bold(), "start", text);
            }
            LegendLine::Line(colour, text) => {
                svg.line(x0, y - 4.0, x0 + 26.0, y - 4.0, colour, 3.0, None);
                svg.text(text_x, y, LABEL, "start", text);
            }
            LegendLine::Item(symbol, text) => {
                legend_symbol(svg, *symbol, x0 + 13.0, y - 4.0);
                svg.text(text_x, y, LABEL, "start", text);
            }
            LegendLine::Text(text) => svg.text(x0, y, LABEL, "start", text),
        }
    }
    y
}

fn legend_symbol(svg: &mut Svg, symbol: Symbol, x: f64, y: f64) {
    match symbol {
        Symbol::Waypoint => {
            svg.circle(x - 4.0, y, 6.0, "#ffffff", WAYPOINT, 2.0, None);
            svg.line(x - 4.0, y, x + 10.0, y, WAYPOINT, 2.0, None);
            svg.polygon(&arrow_head(x + 13.0, y, 0.0, 7.0), WAYPOINT, WAYPOINT, 0.5);
        }
        Symbol::Start => {
            let head = arrow_head(x + 6.0, y, 0.0, 13.0);
            svg.polygon(&head, WAYPOINT, "#ffffff", 1.0);
        }
        Symbol::Post => svg.circle(x, y, 4.0, POST, "#ffffff", 0.8, None),
        Symbol::Wall => svg.rect(x - 12.0, y - 5.0, 24.0, 10.0, WALL, WALL),
        Symbol::Patch(mu, floor) => {
            svg.rect(
                x - 12.0,
                y - 6.0,
                24.0,
                12.0,
                &mu_fill(mu, floor),
                "#3c6fb4",
            );
        }
        Symbol::Range => svg.line(x - 12.0, y, x + 12.0, y, "#8c8c8c", 1.0, Some("6 4")),
    }
}

/// A patch's fill: white at the floor's μ (or above), deep blue at μ = 0.
fn mu_fill(mu: f64, floor_mu: f64) -> String {
    let grip = if floor_mu > 0.0 {
        (mu / floor_mu).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let channel = |ice: f64, dry: f64| (ice + (dry - ice) * grip).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        channel(40.0, 250.0),
        channel(110.0, 250.0),
        channel(210.0, 250.0)
    )
}

/// The smallest of 1, 2 and 5 times a power of ten that is at least `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let power = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|step| *step >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * power)
}

/// A grid or scale value in metres, without a trailing ".0".
fn metres(value: f64) -> String {
    let rounded = (value * 1000.0).round() / 1000.0 + 0.0;
    format!("{rounded}")
}

const LABEL: TextStyle = TextStyle {
    size: 11.0,
    fill: "#222222",
    bold: false,
    halo: false,
};
const AXIS: TextStyle = TextStyle {
    fill: "#666666",
    ..LABEL
};
const POST_LABEL: TextStyle = TextStyle {
    size: 9.0,
    fill: "#444444",
    bold: false,
    halo: true,
};
const WAYPOINT_LABEL: TextStyle = TextStyle {
    size: 12.0,
    fill: WAYPOINT,
    bold: true,
    halo: true,
};
const PATCH_LABEL: TextStyle = TextStyle {
    fill: "#163a6b",
    bold: true,
    halo: true,
    ..LABEL
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(1.0), 1.0);
        assert_eq!(nice_step(1.3), 2.0);
        assert_eq!(nice_step(37.0), 50.0);
        assert_eq!(nice_step(51.0), 100.0);
        assert_eq!(nice_step(f64::NAN), 1.0);
        assert_eq!(metres(-20.0), "-20");
        assert_eq!(metres(0.5), "0.5");
    }

    #[test]
    fn the_frame_keeps_one_scale_and_puts_y_up() {
        let frame = Frame::fit(&[Point::new(0.0, 0.0), Point::new(100.0, 50.0)]);
        let (x0, y0) = frame.px(Point::new(0.0, 0.0));
        let (x1, y1) = frame.px(Point::new(100.0, 50.0));
        assert!(x1 > x0 && y1 < y0, "x right, y up");
        assert!(
            ((x1 - x0) / (y0 - y1) - 2.0).abs() < 1e-9,
            "one scale for both axes"
        );
        assert!(frame.plot_w <= PLOT_MAX_W + 1e-9 && frame.plot_h <= PLOT_MAX_H + 1e-9);
    }

    #[test]
    fn the_seed_picture_shows_every_post_waypoint_and_the_path() {
        let scenario = Scenario::seed().expect("seed");
        let path = scenario.mission_path().expect("plans");
        let view = PathView::new(&scenario, &path).expect("view");
        let svg = world_svg(&scenario, path.length_m(), &view);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        for id in 1..=6 {
            assert!(svg.contains(&format!(">L{id}</text>")), "post L{id}");
        }
        assert!(!svg.contains(">L7</text>"));
        for n in 1..=5 {
            assert!(
                svg.contains(&format!("paint-order=\"stroke\">{n}</text>")),
                "waypoint {n}"
            );
        }
        // The seed's posts are within 50 m all along, so no stretch is red; near (105, 107) post
        // L5 hides L3 behind it for a metre, which is the one orange stretch.
        let drawn = |class: usize| {
            let polyline = format!(
                "stroke=\"{}\" stroke-width=\"3\" stroke-linejoin",
                VIEW_CLASSES[class].0
            );
            svg.matches(&polyline).count()
        };
        assert_eq!((drawn(0), drawn(1)), (0, 1));
        assert!(drawn(2) > 0 && drawn(3) > 0);
    }
}
