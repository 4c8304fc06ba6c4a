//! [`PathView`]: what the lidar sees along the planned path, and how close the path comes to
//! the world's posts and walls. `bikeloop plan` prints these figures and its picture colours
//! the path by them.
//!
//! The posts in view are the sim's own: a [`sim::SimWorld`] of the scenario is moved to each
//! sampled pose of the path and scans, so range, field of view and line of sight (walls and
//! other posts occlude) are exactly a run's, without the noise mattering (only the count of
//! readings is kept). The path is the plan's, not where a run will drive.

use geometry::{Point, Pose};
use serde::Serialize;

use runtime::scenario::Scenario;

/// Spacing of the path samples [m], unless the path is long (see [`MAX_SAMPLES`]).
const STEP_M: f64 = 0.5;
/// At most this many samples: longer paths are sampled more coarsely.
const MAX_SAMPLES: f64 = 4000.0;

/// The lidar's view and the clearance along a planned path.
#[derive(Debug, Clone)]
pub struct PathView {
    /// Spacing of the samples [m].
    pub step_m: f64,
    /// The sampled poses, from the start.
    pub poses: Vec<Pose>,
    /// How many posts the lidar sees from each pose.
    pub posts_in_view: Vec<usize>,
    /// The mean of that count with the walls taken away (`None`: there are no walls).
    pub mean_without_walls: Option<f64>,
    /// The post whose surface the path passes closest to (`index` from 0; its id is `index + 1`).
    pub nearest_post: Option<Nearest>,
    /// The wall the path passes closest to (`index` into `sim.walls`).
    pub nearest_wall: Option<Nearest>,
}

/// The closest approach of the path's centre line to one obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Nearest {
    /// The obstacle's position in its list, from 0.
    pub index: usize,
    /// From the path to the obstacle's surface [m] (0: the path runs through it).
    pub distance_m: f64,
    /// The point of the path where it is closest.
    pub at: Point,
}

/// The share of the path by how many posts are in view, for the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ViewShares {
    /// Sample spacing [m].
    pub step_m: f64,
    /// Share of the samples with no post in view.
    pub none: f64,
    /// Share with exactly one.
    pub one: f64,
    /// Share with two or more (enough to re-initialise from one scan).
    pub two_or_more: f64,
    /// The longest stretch of the path with fewer than two posts in view [m].
    pub longest_below_two_m: f64,
    /// Posts in view, on average over the samples.
    pub mean: f64,
    /// The same with the walls taken away: how much they hide (`None`: no walls).
    pub mean_without_walls: Option<f64>,
}

impl PathView {
    /// Samples `path` and looks from each sample with the scenario's lidar.
    pub fn new(scenario: &Scenario, path: &planner::Path) -> anyhow::Result<Self> {
        let step_m = STEP_M.max(path.length_m() / MAX_SAMPLES);
        let poses = path.sample(step_m);
        let posts_in_view = count_in_view(scenario, &scenario.sim, &poses)?;
        let mean_without_walls = if scenario.sim.walls.is_empty() {
            None
        } else {
            let open = sim::SimConfig {
                walls: Vec::new(),
                ..scenario.sim.clone()
            };
            Some(mean(&count_in_view(scenario, &open, &poses)?))
        };
        let landmarks = &scenario.sim.landmarks;
        let nearest_post = nearest(&poses, landmarks.len(), |i, p| {
            p.distance_to(landmarks[i].centre()) - landmarks[i].radius_m
        });
        let walls = &scenario.sim.walls;
        let nearest_wall = nearest(&poses, walls.len(), |i, p| walls[i].distance_to(p));
        Ok(Self {
            step_m,
            poses,
            posts_in_view,
            mean_without_walls,
            nearest_post,
            nearest_wall,
        })
    }

    /// The shares of the path by posts in view.
    pub fn shares(&self) -> ViewShares {
        let n = self.posts_in_view.len().max(1) as f64;
        let count =
            |f: fn(usize) -> bool| self.posts_in_view.iter().filter(|&&k| f(k)).count() as f64 / n;
        let mut longest = 0usize;
        let mut run = 0usize;
        for &k in &self.posts_in_view {
            run = if k < 2 { run + 1 } else { 0 };
            longest = longest.max(run);
        }
        ViewShares {
            step_m: self.step_m,
            none: count(|k| k == 0),
            one: count(|k| k == 1),
            two_or_more: count(|k| k >= 2),
            longest_below_two_m: longest as f64 * self.step_m,
            mean: mean(&self.posts_in_view),
            mean_without_walls: self.mean_without_walls,
        }
    }
}

/// How many posts the lidar of a world with `config` sees from each of `poses`.
fn count_in_view(
    scenario: &Scenario,
    config: &sim::SimConfig,
    poses: &[Pose],
) -> anyhow::Result<Vec<usize>> {
    let start = scenario.mission.start.to_pose();
    let mut world = sim::SimWorld::new(config, start, scenario.seed)?;
    let mut counts = Vec::with_capacity(poses.len());
    for pose in poses {
        world.kidnap(*pose)?;
        counts.push(world.scan_lidar().observations.len());
    }
    Ok(counts)
}

fn mean(counts: &[usize]) -> f64 {
    counts.iter().sum::<usize>() as f64 / counts.len().max(1) as f64
}

/// The obstacle (of `count`) nearest to any of `poses`, by `distance(obstacle, point)`.
fn nearest(
    poses: &[Pose],
    count: usize,
    distance: impl Fn(usize, Point) -> f64,
) -> Option<Nearest> {
    let mut best: Option<Nearest> = None;
    for index in 0..count {
        for pose in poses {
            let at = pose.position();
            let distance_m = distance(index, at).max(0.0);
            if best.is_none_or(|b| distance_m < b.distance_m) {
                best = Some(Nearest {
                    index,
                    distance_m,
                    at,
                });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight 40 m mission along y = 0 with posts at the given points and walls given as
    /// `(centre, half extents)`.
    fn corridor(posts: &[(f64, f64)], walls: &[([f64; 2], [f64; 2])]) -> Scenario {
        let mut scenario = Scenario::seed().expect("seed");
        scenario.mission.start = planner::PoseConfig {
            x: 0.0,
            y: 0.0,
            heading_deg: 0.0,
        };
        scenario.mission.waypoints = vec![planner::PoseConfig {
            x: 40.0,
            y: 0.0,
            heading_deg: 0.0,
        }];
        scenario.sim.landmarks = posts
            .iter()
            .map(|&(x, y)| sim::LandmarkConfig::new(x, y, 0.01, 0.25))
            .collect();
        scenario.sim.walls = walls
            .iter()
            .map(|&(centre_m, half_extents_m)| sim::WallConfig {
                centre_m,
                half_extents_m,
                angle_deg: 0.0,
            })
            .collect();
        scenario.sim.lidar.max_range_m = 15.0;
        scenario
    }

    fn view_of(scenario: &Scenario) -> PathView {
        let path = scenario.mission_path().expect("plans");
        PathView::new(scenario, &path).expect("view")
    }

    #[test]
    fn posts_are_counted_within_range_and_line_of_sight_only() {
        // Two posts beside the start; a wall between the path and a third post at x = 30.
        let scenario = corridor(
            &[(0.0, 5.0), (5.0, -5.0), (30.0, 8.0)],
            &[([30.0, 4.0], [6.0, 0.5])],
        );
        let view = view_of(&scenario);
        assert_eq!(view.step_m, STEP_M);
        assert_eq!(view.poses.len(), 81);
        // At the start both near posts are in range; the far one is 31 m off.
        assert_eq!(view.posts_in_view[0], 2);
        // At x = 30 the third post is 8 m away but behind the wall; the others are 25+ m away.
        assert_eq!(view.posts_in_view[60], 0);
        let shares = view.shares();
        assert!((shares.none + shares.one + shares.two_or_more - 1.0).abs() < 1e-12);
        assert!(shares.longest_below_two_m > 10.0, "{shares:?}");
        // Without the wall the third post is seen from x = 30.
        let open = view_of(&corridor(&[(0.0, 5.0), (5.0, -5.0), (30.0, 8.0)], &[]));
        assert_eq!(open.posts_in_view[60], 1);
        assert_eq!(open.mean_without_walls, None);
        let hidden = shares.mean_without_walls.expect("walls") - shares.mean;
        assert!(hidden > 0.0, "the wall hides the third post: {shares:?}");
        assert!((shares.mean_without_walls.expect("walls") - open.shares().mean).abs() < 1e-12);
    }

    #[test]
    fn the_nearest_post_and_wall_are_measured_to_their_surfaces() {
        let scenario = corridor(&[(10.0, 3.0), (20.0, -1.2)], &[([30.0, 4.0], [6.0, 0.5])]);
        let view = view_of(&scenario);
        let post = view.nearest_post.expect("posts");
        assert_eq!(post.index, 1);
        assert!((post.distance_m - 1.0).abs() < 1e-9, "{post:?}");
        assert!((post.at.x - 20.0).abs() < 1e-9);
        let wall = view.nearest_wall.expect("walls");
        assert_eq!(wall.index, 0);
        assert!((wall.distance_m - 3.5).abs() < 1e-9, "{wall:?}");
        assert!(corridor(&[(10.0, 3.0)], &[]).sim.walls.is_empty());
        assert!(
            view_of(&corridor(&[(10.0, 3.0)], &[]))
                .nearest_wall
                .is_none()
        );
    }
}
