//! The seed scenario's world: where its six landmark posts stand, the lidar range that
//! goes with them, and the seed route they were placed for.
//!
//! The seed report gives the landmark noise (landmarks 1-3: range variance 0.01 m²,
//! landmarks 4-6: 0.09 m²; bearing variance 0.25 rad² for all) but not the positions, so
//! they are chosen here for the seed route: start (0, 10, 0°), then waypoints (60, 60, 45°),
//! (80, 120, 30°), (150, 70, -90°), (100, 30, -120°), (50, 0, -180°), Dubins radius 5 m.
//!
//! # The layout
//!
//! | id | position (m) | range var (m²) | next to |
//! |----|--------------|----------------|---------|
//! | 1  | (45, 25)     | 0.01           | leg 1 (start → wp 1), inside of leg 5 |
//! | 2  | (55, 95)     | 0.01           | leg 2 (wp 1 → wp 2), outside |
//! | 3  | (105, 65)    | 0.01           | inside of the loop, legs 3 and 4 |
//! | 4  | (20, 50)     | 0.09           | leg 1, outside |
//! | 5  | (105, 85)    | 0.09           | leg 3 (wp 2 → wp 3), inside |
//! | 6  | (90, 10)     | 0.09           | leg 5 (wp 4 → wp 5), outside |
//!
//! Why: the route is a 350 m loop whose end (50, 0) comes back near its start, so posts
//! inside the loop serve two legs each. The positions came from a small random search that
//! maximised the share of route samples with at least two posts in range, then were rounded
//! to 5 m. Constraints: every post is at least 12 m from the polyline through the waypoints
//! (a Dubins turn of radius 5 m bulges at most ~10 m off it, so the robot never drives into
//! a post), at least 20 m from every other post (little mutual occlusion), and the accurate
//! posts 1-3 are spread so that one of them is always within range.
//!
//! Coverage along the polyline sampled every 0.5 m (checked by the tests below):
//! with the default lidar range of [`LIDAR_MAX_RANGE_M`] = 50 m, at least two posts are in
//! range at 100 % of the samples and at least three at ~35 %; at 45 m the share with two
//! drops to ~97 %, at 40 m to ~70 %. So 50 m (a common outdoor 2D lidar range) it is.
//!
//! Deliberately absent: the route itself as a planner input (the planner owns Dubins paths;
//! [`SEED_ROUTE`] here is only the straight-line approximation used to place the posts).

use geometry::{Point, Pose};

use crate::landmark_config::LandmarkConfig;

/// Default lidar maximum range [m], chosen with the landmark layout (see the module doc).
pub const LIDAR_MAX_RANGE_M: f64 = 50.0;

/// The seed mission: start pose, then the five waypoints (degrees as in the seed's table).
pub const SEED_ROUTE: [(f64, f64, f64); 6] = [
    (0.0, 10.0, 0.0),
    (60.0, 60.0, 45.0),
    (80.0, 120.0, 30.0),
    (150.0, 70.0, -90.0),
    (100.0, 30.0, -120.0),
    (50.0, 0.0, -180.0),
];

/// Landmark centres [m], in id order (id = index + 1).
const LANDMARK_CENTRES_M: [(f64, f64); 6] = [
    (45.0, 25.0),
    (55.0, 95.0),
    (105.0, 65.0),
    (20.0, 50.0),
    (105.0, 85.0),
    (90.0, 10.0),
];

/// The seed's range variances per landmark [m²].
const LANDMARK_RANGE_VARS: [f64; 6] = [0.01, 0.01, 0.01, 0.09, 0.09, 0.09];

/// The seed's bearing variance [rad²] (large, but it is the seed's).
const LANDMARK_BEARING_VAR: f64 = 0.25;

/// The six seed landmarks, in id order.
pub fn landmarks() -> Vec<LandmarkConfig> {
    LANDMARK_CENTRES_M
        .iter()
        .zip(LANDMARK_RANGE_VARS)
        .map(|(&(x, y), range_var)| LandmarkConfig::new(x, y, range_var, LANDMARK_BEARING_VAR))
        .collect()
}

/// The seed start pose, (0, 10) heading 0.
pub fn start_pose() -> Pose {
    let (x, y, heading_deg) = SEED_ROUTE[0];
    Pose::from_degrees(x, y, heading_deg)
}

/// Points every `spacing_m` along the polyline start → waypoints, the last waypoint included.
pub fn route_polyline_samples(spacing_m: f64) -> Vec<Point> {
    let mut samples = Vec::new();
    let spacing_m = if spacing_m > 0.0 { spacing_m } else { 1.0 };
    for leg in SEED_ROUTE.windows(2) {
        let from = Point::new(leg[0].0, leg[0].1);
        let to = Point::new(leg[1].0, leg[1].1);
        let length_m = from.distance_to(to);
        let n_samples = (length_m / spacing_m).ceil().max(1.0) as usize;
        for k in 0..n_samples {
            let t = k as f64 / n_samples as f64;
            samples.push(Point::new(
                from.x + t * (to.x - from.x),
                from.y + t * (to.y - from.y),
            ));
        }
    }
    let (x, y, _) = SEED_ROUTE[SEED_ROUTE.len() - 1];
    samples.push(Point::new(x, y));
    samples
}

#[cfg(test)]
mod tests {
    use super::*;

    fn share_with_at_least(count: usize, range_m: f64, landmarks: &[LandmarkConfig]) -> f64 {
        let samples = route_polyline_samples(0.5);
        let covered = samples
            .iter()
            .filter(|p| {
                landmarks
                    .iter()
                    .filter(|l| p.distance_to(l.centre()) <= range_m)
                    .count()
                    >= count
            })
            .count();
        covered as f64 / samples.len() as f64
    }

    fn distance_to_segment(p: Point, a: Point, b: Point) -> f64 {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let t = (((p.x - a.x) * dx + (p.y - a.y) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        p.distance_to(Point::new(a.x + t * dx, a.y + t * dy))
    }

    #[test]
    fn two_landmarks_in_range_along_the_whole_route() {
        let landmarks = landmarks();
        let at_default = share_with_at_least(2, LIDAR_MAX_RANGE_M, &landmarks);
        assert!(
            at_default >= 0.99,
            "share with >= 2 in range at 50 m: {at_default}"
        );
        // The margin: 5 m less range still covers > 95 %.
        let at_45 = share_with_at_least(2, 45.0, &landmarks);
        assert!(at_45 >= 0.95, "share with >= 2 in range at 45 m: {at_45}");
        // And 40 m would not have been enough (so the range choice is not arbitrary).
        assert!(share_with_at_least(2, 40.0, &landmarks) < 0.9);
        // One accurate landmark (ids 1-3) is always in range.
        assert!(share_with_at_least(1, LIDAR_MAX_RANGE_M, &landmarks[..3]) >= 0.999);
    }

    #[test]
    fn posts_stand_clear_of_the_route_and_of_each_other() {
        let landmarks = landmarks();
        for landmark in &landmarks {
            let clearance_m = SEED_ROUTE
                .windows(2)
                .map(|leg| {
                    distance_to_segment(
                        landmark.centre(),
                        Point::new(leg[0].0, leg[0].1),
                        Point::new(leg[1].0, leg[1].1),
                    )
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                clearance_m >= 12.0 - 1e-9,
                "{landmark:?} is {clearance_m} m from the route"
            );
        }
        for (i, a) in landmarks.iter().enumerate() {
            for b in &landmarks[i + 1..] {
                assert!(a.centre().distance_to(b.centre()) >= 20.0);
            }
        }
    }

    #[test]
    fn polyline_samples_cover_the_route_ends() {
        let samples = route_polyline_samples(0.5);
        assert_eq!(samples[0], Point::new(0.0, 10.0));
        assert_eq!(samples[samples.len() - 1], Point::new(50.0, 0.0));
        let total_m: f64 = samples.windows(2).map(|w| w[0].distance_to(w[1])).sum();
        // 78.10 + 63.25 + 86.02 + 64.03 + 58.31 = 349.7 m.
        assert!((total_m - 349.71).abs() < 0.05, "{total_m}");
        assert_eq!(start_pose(), Pose::new(0.0, 10.0, 0.0));
    }
}
