//! The shortest path between two poses for a car that only drives forwards with a
//! bounded turn rate: [`DubinsPath`], the six [`Word`]s, and the closed-form
//! solution of each word ([`lsl`], [`rsr`], [`lsr`], [`rsl`], [`rlr`], [`lrl`]).
//!
//! This file owns the single-leg geometry. It deliberately knows nothing of
//! waypoints or configuration files (see [`crate::mission`]), of how a path is
//! followed (the controller), of obstacles, or of reversing (Reeds–Shepp).
//!
//! # Model
//!
//! A Dubins car moves forwards along a curve of curvature at most 1/ρ (turn radius
//! ρ). Dubins (1957, *On curves of minimal length with a constraint on average
//! curvature, and with prescribed initial and terminal positions and tangents*,
//! Amer. J. Math. 79, 497–516) proved that a shortest such curve between two poses
//! is made of at most three pieces, each an arc of radius ρ turning left (L) or
//! right (R), or a straight line (S), in one of six words: CSC = LSL, RSR, LSR, RSL
//! or CCC = RLR, LRL; and that the middle arc of a shortest CCC is longer than πρ.
//! Shkel & Lumelsky (2001, *Classification of the Dubins set*, Robotics and
//! Autonomous Systems 34, 179–202) give the closed forms in a normalised frame,
//! which this module follows.
//!
//! # Normalised formulation
//!
//! With Δ = goal − start, D = |Δ| and θ = atan2(Δy, Δx), scale by 1/ρ and rotate
//! by −θ, so that the start lies at the origin and the goal at (d, 0):
//!
//! ```text
//! d = D / ρ,    α = ψ_start − θ,    β = ψ_goal − θ.
//! ```
//!
//! Each word then has normalised segment lengths (t, p, q): arcs in radians, the
//! line in units of ρ, and the path is ρ (t + p + q) long. A pose (x, y, ψ) has
//! its left turning circle centred at (x − sin ψ, y + cos ψ) and its right one at
//! (x + sin ψ, y − cos ψ); so the start's circles are `Ls = (−sin α, cos α)`,
//! `Rs = (sin α, −cos α)` and the goal's `Lg = (d − sin β, cos β)`,
//! `Rg = (d + sin β, −cos β)`. With v the vector between the two circle centres a
//! word uses, φ = atan2(v) and mod(x) ∈ [0, 2π):
//!
//! ```text
//! LSL  v = Lg − Ls   p = |v|                          t = mod(φ − α)            q = mod(β − φ)
//! RSR  v = Rg − Rs   p = |v|                          t = mod(α − φ)            q = mod(φ − β)
//! LSR  v = Rg − Ls   p = √(|v|² − 4), ψ = φ + atan2(2, p)   t = mod(ψ − α)      q = mod(ψ − β)
//! RSL  v = Lg − Rs   p = √(|v|² − 4), ψ = φ − atan2(2, p)   t = mod(α − ψ)      q = mod(β − ψ)
//! RLR  v = Rg − Rs   γ = acos(|v| / 4), p = π + 2γ    t = mod(α − φ + π/2 + γ)  q = mod(φ − β + π/2 + γ)
//! LRL  v = Lg − Ls   γ = acos(|v| / 4), p = π + 2γ    t = mod(φ − α + π/2 + γ)  q = mod(β − φ + π/2 + γ)
//! ```
//!
//! ψ is the heading of the inner tangent; LSR and RSL need |v| ≥ 2, RLR and LRL
//! need |v| ≤ 4. In CCC, γ is the base angle of the isosceles triangle formed by
//! the outer circles' centres and the middle circle's (sides 2, 2, |v|). Expanding
//! |v|² gives Shkel & Lumelsky's expressions, e.g. for LSL
//! p² = 2 + d² − 2 cos(α − β) + 2d (sin α − sin β). Of the two middle circles that
//! touch both outer ones, the formulas take the one whose middle arc is the long
//! way round, p = 2π − acos(1 − |v|²/8) ∈ (π, 2π]; the other (middle arc
//! acos(1 − |v|²/8) < π, as some implementations compute it) is never a shortest
//! path, which is the "wrong RLR/LRL" bug of other libraries.
//!
//! # Numerical robustness
//!
//! Every tolerance below is [`NORMALISED_TOLERANCE`] (1e-9, in radians or units of
//! ρ), so a path that used one misses the goal by at most about 1e-9 ρ.
//!
//! * p (CSC) and |v| are computed from the components of v, never from the
//!   expanded p², which cancels catastrophically when the circles nearly coincide.
//! * `mod` maps values within the tolerance of 2π to 0: a true 0 that rounding made
//!   slightly negative must not become a full loop (goal on the start's turning
//!   circle, headings differing by 2π or by 1e-15).
//! * LSL and RSR with concentric circles (p below the tolerance) have no defined
//!   line direction (φ is rounding noise); the path is the single arc between the
//!   headings, mod(β − α) resp. mod(α − β).
//! * √ and acos arguments within the tolerance outside their domain (tangent or
//!   touching circles) are clamped onto it instead of giving NaN. The squared
//!   inner-tangent length of LSR/RSL is also taken as 0 when within the tolerance
//!   above 0: √ would amplify its rounding (1e-16 → a 1e-8 line) and tilt the
//!   tangent just enough to turn a zero arc into a full loop.
//! * [`DubinsPath::shortest`] breaks near-ties (relative [`TIE_TOLERANCE`]) by the
//!   order of [`Word::ALL`], so a rigid motion of both poses cannot flip the word.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt;

use geometry::{Point, Pose, wrap_angle, wrap_to_tau};

use crate::path::Segment;

/// Numerical tolerance of the normalised problem, in radians (arcs) or units of
/// the turn radius (lines, circle distances). See the module doc.
pub const NORMALISED_TOLERANCE: f64 = 1e-9;

/// Relative length difference below which [`DubinsPath::shortest`] treats two
/// words as equally long and keeps the earlier one in [`Word::ALL`].
pub const TIE_TOLERANCE: f64 = 1e-10;

/// One of the six Dubins words: the steering of the three segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Word {
    /// Left, straight, left.
    Lsl,
    /// Right, straight, right.
    Rsr,
    /// Left, straight, right.
    Lsr,
    /// Right, straight, left.
    Rsl,
    /// Right, left, right.
    Rlr,
    /// Left, right, left.
    Lrl,
}

/// How one segment steers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Steer {
    /// Arc turning left (counter-clockwise) at the turn radius.
    Left,
    /// Straight line.
    Straight,
    /// Arc turning right (clockwise) at the turn radius.
    Right,
}

impl Word {
    /// All six words, in the order used to break ties.
    pub const ALL: [Word; 6] = [
        Word::Lsl,
        Word::Rsr,
        Word::Lsr,
        Word::Rsl,
        Word::Rlr,
        Word::Lrl,
    ];

    /// The steering of the three segments, in travel order.
    pub const fn steers(self) -> [Steer; 3] {
        use Steer::{Left as L, Right as R, Straight as S};
        match self {
            Word::Lsl => [L, S, L],
            Word::Rsr => [R, S, R],
            Word::Lsr => [L, S, R],
            Word::Rsl => [R, S, L],
            Word::Rlr => [R, L, R],
            Word::Lrl => [L, R, L],
        }
    }

    /// True for the CCC words (RLR, LRL), whose middle segment is an arc.
    pub const fn is_ccc(self) -> bool {
        matches!(self, Word::Rlr | Word::Lrl)
    }

    /// Normalised segment lengths (t, p, q) of this word for the normalised
    /// problem (d, α, β), or `None` when the word is infeasible.
    pub fn normalised_lengths(self, d: f64, alpha: f64, beta: f64) -> Option<[f64; 3]> {
        match self {
            Word::Lsl => lsl(d, alpha, beta),
            Word::Rsr => rsr(d, alpha, beta),
            Word::Lsr => lsr(d, alpha, beta),
            Word::Rsl => rsl(d, alpha, beta),
            Word::Rlr => rlr(d, alpha, beta),
            Word::Lrl => lrl(d, alpha, beta),
        }
    }
}

impl fmt::Display for Word {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Word::Lsl => "LSL",
            Word::Rsr => "RSR",
            Word::Lsr => "LSR",
            Word::Rsl => "RSL",
            Word::Rlr => "RLR",
            Word::Lrl => "LRL",
        };
        f.write_str(name)
    }
}

impl Steer {
    /// Signed turn direction: +1 left, 0 straight, −1 right.
    pub const fn sign(self) -> f64 {
        match self {
            Steer::Left => 1.0,
            Steer::Straight => 0.0,
            Steer::Right => -1.0,
        }
    }
}

/// A Dubins path of one word from `start` to `goal` at a given turn radius.
///
/// Built only by [`DubinsPath::shortest`] or [`DubinsPath::with_word`], so the
/// segment lengths always join the two poses (within about 1e-9 ρ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DubinsPath {
    start: Pose,
    goal: Pose,
    turn_radius_m: f64,
    word: Word,
    segments_m: [f64; 3],
}

impl DubinsPath {
    /// The shortest of the six words from `start` to `goal` at turn radius
    /// `turn_radius_m` [m].
    ///
    /// `None` only when the radius is not finite and > 0, a pose is not finite, or
    /// the geometry overflows. RSR is always feasible, so any valid input has a path.
    /// Words within [`TIE_TOLERANCE`] of the shortest count as equal and the first
    /// of them in [`Word::ALL`] is returned.
    pub fn shortest(start: Pose, goal: Pose, turn_radius_m: f64) -> Option<DubinsPath> {
        let candidates = Word::ALL.map(|word| Self::with_word(start, goal, turn_radius_m, word));
        let min_length_m = candidates
            .iter()
            .flatten()
            .map(DubinsPath::length_m)
            .fold(f64::INFINITY, f64::min);
        let tie_m = TIE_TOLERANCE * min_length_m.max(turn_radius_m);
        candidates
            .into_iter()
            .flatten()
            .find(|path| path.length_m() <= min_length_m + tie_m)
    }

    /// The path of the given `word`, or `None` when that word cannot join the poses
    /// (or the input is invalid, as for [`DubinsPath::shortest`]).
    pub fn with_word(
        start: Pose,
        goal: Pose,
        turn_radius_m: f64,
        word: Word,
    ) -> Option<DubinsPath> {
        let (d, alpha, beta) = normalise(start, goal, turn_radius_m)?;
        let [t, p, q] = word.normalised_lengths(d, alpha, beta)?;
        let segments_m = [t * turn_radius_m, p * turn_radius_m, q * turn_radius_m];
        if !segments_m.iter().all(|l| l.is_finite()) {
            return None;
        }
        Some(DubinsPath {
            start,
            goal,
            turn_radius_m,
            word,
            segments_m,
        })
    }

    /// The start pose, as given.
    pub fn start(&self) -> Pose {
        self.start
    }

    /// The goal pose, as given.
    pub fn goal(&self) -> Pose {
        self.goal
    }

    /// Turn radius ρ [m].
    pub fn turn_radius_m(&self) -> f64 {
        self.turn_radius_m
    }

    /// The word of this path.
    pub fn word(&self) -> Word {
        self.word
    }

    /// Lengths of the three segments [m], in travel order (an arc's length is ρ
    /// times its swept angle).
    pub fn segments_m(&self) -> [f64; 3] {
        self.segments_m
    }

    /// Total length [m].
    pub fn length_m(&self) -> f64 {
        self.segments_m.iter().sum()
    }

    /// Centres of the path's turning circles in travel order: the start circle,
    /// the middle one for CCC only ([`DubinsPath::middle_centre`]), the goal circle.
    /// So two points for CSC, three for CCC.
    pub fn circle_centres(&self) -> Vec<Point> {
        let [first, _, last] = self.word.steers();
        let rho = self.turn_radius_m;
        std::iter::once(circle_centre(self.start, first, rho))
            .chain(self.middle_centre())
            .chain(std::iter::once(circle_centre(self.goal, last, rho)))
            .collect()
    }

    /// Centre of the middle turning circle of a CCC path; `None` for CSC.
    pub fn middle_centre(&self) -> Option<Point> {
        let middle = self.word.steers()[1];
        (middle != Steer::Straight)
            .then(|| circle_centre(self.exit_point(), middle, self.turn_radius_m))
    }

    /// Pose at the end of the first segment (the tangent exit from the start
    /// circle), heading in (−π, π].
    pub fn exit_point(&self) -> Pose {
        self.boundary_poses()[1]
    }

    /// Pose at the start of the third segment (the tangent entry into the goal
    /// circle), heading in (−π, π].
    pub fn entry_point(&self) -> Pose {
        self.boundary_poses()[2]
    }

    /// Pose at arc length `s_m` from the start, clamped to [0, length]; heading in
    /// (−π, π]. Exact closed form per segment (no integration), so
    /// `pose_at(length_m())` is the goal up to rounding (and the module's 1e-9 ρ
    /// tolerance).
    pub fn pose_at(&self, s_m: f64) -> Pose {
        let poses = self.boundary_poses();
        if s_m.is_nan() || s_m <= 0.0 {
            return poses[0];
        }
        let mut remaining_m = s_m;
        for ((steer, length_m), from) in self
            .word
            .steers()
            .into_iter()
            .zip(self.segments_m)
            .zip(poses)
        {
            if remaining_m < length_m {
                return advance(from, steer, remaining_m, self.turn_radius_m);
            }
            remaining_m -= length_m;
        }
        poses[3]
    }

    /// Poses every `step_m` metres from the start, always ending with the exact
    /// endpoint `pose_at(length_m())` (a regular sample closer than 1e-9 step to
    /// it is replaced by it). Empty when `step_m` is not finite and > 0.
    pub fn sample(&self, step_m: f64) -> Vec<Pose> {
        if !(step_m.is_finite() && step_m > 0.0) {
            return Vec::new();
        }
        let length_m = self.length_m();
        let n_steps = (length_m / step_m).floor() as usize;
        let mut poses: Vec<Pose> = (0..=n_steps)
            .map(|i| i as f64 * step_m)
            .filter(|&s_m| length_m - s_m > 1e-9 * step_m)
            .map(|s_m| self.pose_at(s_m))
            .collect();
        poses.push(self.boundary_poses()[3]);
        poses
    }

    /// The three segments as the controller's [`Segment`]s: arcs with signed
    /// sweep (zero-length ones kept, so a CSC path is always arc, line, arc). Each
    /// segment starts where the previous one ends.
    pub fn segments(&self) -> [Segment; 3] {
        let poses = self.boundary_poses();
        let rho = self.turn_radius_m;
        let steers = self.word.steers();
        std::array::from_fn(|i| match steers[i] {
            Steer::Straight => Segment::line(poses[i].position(), poses[i + 1].position()),
            steer => Segment::arc(
                circle_centre(poses[i], steer, rho),
                rho,
                wrap_angle(poses[i].heading - steer.sign() * FRAC_PI_2),
                steer.sign() * self.segments_m[i] / rho,
            ),
        })
    }

    /// Start, exit, entry and end poses, each from the previous by the closed form.
    fn boundary_poses(&self) -> [Pose; 4] {
        let steers = self.word.steers();
        let start = Pose::new(self.start.x, self.start.y, wrap_angle(self.start.heading));
        let exit = advance(start, steers[0], self.segments_m[0], self.turn_radius_m);
        let entry = advance(exit, steers[1], self.segments_m[1], self.turn_radius_m);
        let end = advance(entry, steers[2], self.segments_m[2], self.turn_radius_m);
        [start, exit, entry, end]
    }
}

/// The normalised problem (d, α, β) of the module doc, with α and β in (−π, π];
/// `None` for invalid input or when d overflows.
pub fn normalise(start: Pose, goal: Pose, turn_radius_m: f64) -> Option<(f64, f64, f64)> {
    if !(turn_radius_m.is_finite() && turn_radius_m > 0.0 && start.is_finite() && goal.is_finite())
    {
        return None;
    }
    let (dx, dy) = (goal.x - start.x, goal.y - start.y);
    let d = dx.hypot(dy) / turn_radius_m;
    if !d.is_finite() {
        return None;
    }
    let theta = dy.atan2(dx);
    Some((
        d,
        wrap_angle(start.heading - theta),
        wrap_angle(goal.heading - theta),
    ))
}

/// LSL: left arc, line, left arc. Always feasible.
pub fn lsl(d: f64, alpha: f64, beta: f64) -> Option<[f64; 3]> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (vx, vy) = (d - sb + sa, cb - ca);
    let p = vx.hypot(vy);
    if p < NORMALISED_TOLERANCE {
        return Some([mod2pi(beta - alpha), 0.0, 0.0]);
    }
    let phi = vy.atan2(vx);
    Some([mod2pi(phi - alpha), p, mod2pi(beta - phi)])
}

/// RSR: right arc, line, right arc. Always feasible.
pub fn rsr(d: f64, alpha: f64, beta: f64) -> Option<[f64; 3]> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (vx, vy) = (d + sb - sa, ca - cb);
    let p = vx.hypot(vy);
    if p < NORMALISED_TOLERANCE {
        return Some([mod2pi(alpha - beta), 0.0, 0.0]);
    }
    let phi = vy.atan2(vx);
    Some([mod2pi(alpha - phi), p, mod2pi(phi - beta)])
}

/// LSR: left arc, inner tangent, right arc. Needs the circles ≥ 2ρ apart.
pub fn lsr(d: f64, alpha: f64, beta: f64) -> Option<[f64; 3]> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (vx, vy) = (d + sb + sa, -cb - ca);
    let p = clamped_sqrt(vx * vx + vy * vy - 4.0)?;
    let psi = vy.atan2(vx) + 2.0f64.atan2(p);
    Some([mod2pi(psi - alpha), p, mod2pi(psi - beta)])
}

/// RSL: right arc, inner tangent, left arc. Needs the circles ≥ 2ρ apart.
pub fn rsl(d: f64, alpha: f64, beta: f64) -> Option<[f64; 3]> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (vx, vy) = (d - sb - sa, cb + ca);
    let p = clamped_sqrt(vx * vx + vy * vy - 4.0)?;
    let psi = vy.atan2(vx) - 2.0f64.atan2(p);
    Some([mod2pi(alpha - psi), p, mod2pi(beta - psi)])
}

/// RLR: right arc, left arc (longer than π), right arc. Needs the circles ≤ 4ρ
/// apart.
pub fn rlr(d: f64, alpha: f64, beta: f64) -> Option<[f64; 3]> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (vx, vy) = (d + sb - sa, ca - cb);
    let gamma = clamped_acos(vx.hypot(vy) / 4.0)?;
    let phi = vy.atan2(vx);
    let t = mod2pi(alpha - phi + FRAC_PI_2 + gamma);
    let q = mod2pi(phi - beta + FRAC_PI_2 + gamma);
    Some([t, PI + 2.0 * gamma, q])
}

/// LRL: left arc, right arc (longer than π), left arc. Needs the circles ≤ 4ρ
/// apart.
pub fn lrl(d: f64, alpha: f64, beta: f64) -> Option<[f64; 3]> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (vx, vy) = (d - sb + sa, cb - ca);
    let gamma = clamped_acos(vx.hypot(vy) / 4.0)?;
    let phi = vy.atan2(vx);
    let t = mod2pi(phi - alpha + FRAC_PI_2 + gamma);
    let q = mod2pi(beta - phi + FRAC_PI_2 + gamma);
    Some([t, PI + 2.0 * gamma, q])
}

/// An arc's swept angle in [0, 2π): `x` wrapped, with values within
/// [`NORMALISED_TOLERANCE`] of 2π taken as 0 (rounding of a true zero).
fn mod2pi(x: f64) -> f64 {
    let wrapped = wrap_to_tau(x);
    if TAU - wrapped < NORMALISED_TOLERANCE {
        0.0
    } else {
        wrapped
    }
}

/// √x of a squared tangent length: `None` for x ≤ −tolerance (circles overlap),
/// 0 for |x| < tolerance (circles touch, up to a gap of tolerance/4 ρ), else √x.
///
/// Clamping on both sides matters: √ turns a rounding error of 1e-16 in x into
/// a tangent of 1e-8 that tilts the tangent by 5e-9 rad, enough to turn an arc of
/// "0" into one of 2π − 5e-9 (beyond the `mod2pi` tolerance).
fn clamped_sqrt(x: f64) -> Option<f64> {
    (x > -NORMALISED_TOLERANCE).then(|| {
        if x < NORMALISED_TOLERANCE {
            0.0
        } else {
            x.sqrt()
        }
    })
}

/// acos(x) for x ≥ 0, with x in (1, 1 + tolerance) clamped to 1; `None` above that.
fn clamped_acos(x: f64) -> Option<f64> {
    (x < 1.0 + NORMALISED_TOLERANCE).then(|| x.min(1.0).acos())
}

/// The pose reached from `from` after `length_m` of `steer`, in closed form: a
/// line, or for an arc the chord 2ρ sin(l / 2ρ) along the arc's mean heading
/// (no difference of nearly equal sines, so short arcs stay accurate).
fn advance(from: Pose, steer: Steer, length_m: f64, turn_radius_m: f64) -> Pose {
    let delta_heading = steer.sign() * length_m / turn_radius_m;
    let chord_m = match steer {
        Steer::Straight => length_m,
        Steer::Left | Steer::Right => 2.0 * turn_radius_m * (0.5 * length_m / turn_radius_m).sin(),
    };
    let p = from
        .position()
        .offset(from.heading + 0.5 * delta_heading, chord_m);
    Pose::new(p.x, p.y, wrap_angle(from.heading + delta_heading))
}

/// Centre of the turning circle of `pose` for `steer` (the pose itself when straight).
fn circle_centre(pose: Pose, steer: Steer, turn_radius_m: f64) -> Point {
    pose.position().offset(
        pose.heading + steer.sign() * FRAC_PI_2,
        steer.sign().abs() * turn_radius_m,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn straight_ahead_is_pure_line_for_every_csc_word() {
        for word in [Word::Lsl, Word::Rsr, Word::Lsr, Word::Rsl] {
            let lengths = word.normalised_lengths(3.0, 0.0, 0.0);
            assert!(
                lengths.is_some_and(|l| close(l, [0.0, 3.0, 0.0])),
                "{word}: {lengths:?}"
            );
        }
    }

    #[test]
    fn quarter_left_turn_is_lsl_single_arc() {
        // Start at the origin heading +x, goal (1, 1) heading +y: a quarter of the
        // unit left circle about (0, 1). Normalised: d = √2, θ = π/4, α = −π/4, β = π/4.
        let lengths = lsl(2f64.sqrt(), -PI / 4.0, PI / 4.0);
        assert!(
            lengths.is_some_and(|l| close(l, [FRAC_PI_2, 0.0, 0.0])),
            "{lengths:?}"
        );
    }

    #[test]
    fn inner_tangent_words_need_two_radii_between_circles() {
        // Start heading +y, goal 4/3 ahead heading −y: Ls = (−1, 0) and Rg = (1/3, 0)
        // are 4/3 apart, as are Rs = (1, 0) and Lg = (7/3, 0); the inner tangent needs 2.
        assert_eq!(lsr(4.0 / 3.0, FRAC_PI_2, -FRAC_PI_2), None);
        assert_eq!(rsl(4.0 / 3.0, FRAC_PI_2, -FRAC_PI_2), None);
        // Goal 1 ahead, same heading: Ls = (0, 1), Rg = (1, −1), √5 apart, LSR = [0, 1, 0].
        assert!(lsr(1.0, 0.0, 0.0).is_some_and(|l| close(l, [0.0, 1.0, 0.0])));
        // Goal 5 ahead: LSR line = √(5² + 2² − 4) = 5 with zero arcs.
        assert!(lsr(5.0, 0.0, 0.0).is_some_and(|l| close(l, [0.0, 5.0, 0.0])));
    }

    #[test]
    fn ccc_words_need_circles_at_most_four_radii_apart() {
        // Same heading 5 ahead: right circles 5 apart (> 4).
        assert_eq!(rlr(5.0, 0.0, 0.0), None);
        assert_eq!(lrl(5.0, 0.0, 0.0), None);
        // Circles exactly 4 apart: γ = 0, middle arc π, outer arcs π/2 each.
        assert!(rlr(4.0, 0.0, 0.0).is_some_and(|l| close(l, [FRAC_PI_2, PI, FRAC_PI_2])));
        assert!(lrl(4.0, 0.0, 0.0).is_some_and(|l| close(l, [FRAC_PI_2, PI, FRAC_PI_2])));
    }

    #[test]
    fn mod2pi_takes_rounded_zero_as_zero_not_a_full_loop() {
        assert_eq!(mod2pi(-1e-15), 0.0);
        assert_eq!(mod2pi(TAU - 1e-12), 0.0);
        assert_eq!(mod2pi(TAU), 0.0);
        assert!((mod2pi(-0.5) - (TAU - 0.5)).abs() < 1e-15);
        assert!((mod2pi(TAU - 1e-6) - (TAU - 1e-6)).abs() < 1e-15);
    }

    #[test]
    fn clamps_only_within_tolerance() {
        assert_eq!(clamped_sqrt(-1e-16), Some(0.0));
        assert_eq!(clamped_sqrt(1e-16), Some(0.0));
        assert_eq!(clamped_sqrt(-1e-6), None);
        assert_eq!(clamped_sqrt(1e-6), Some(1e-3));
        assert_eq!(clamped_acos(1.0 + 1e-16), Some(0.0));
        assert_eq!(clamped_acos(1.0 + 1e-6), None);
    }

    #[test]
    fn word_display_and_steers() {
        let names: Vec<String> = Word::ALL.iter().map(Word::to_string).collect();
        assert_eq!(names, ["LSL", "RSR", "LSR", "RSL", "RLR", "LRL"]);
        assert_eq!(
            Word::Rsl.steers(),
            [Steer::Right, Steer::Straight, Steer::Left]
        );
        assert!(Word::Lrl.is_ccc() && !Word::Lsr.is_ccc());
    }

    #[test]
    fn advance_half_circle_left() {
        let end = advance(Pose::new(0.0, 0.0, 0.0), Steer::Left, PI * 2.0, 2.0);
        assert!(end.x.abs() < 1e-12 && (end.y - 4.0).abs() < 1e-12);
        assert!((wrap_angle(end.heading - PI)).abs() < 1e-12);
    }
}
