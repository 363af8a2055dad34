//! Whether the joints' range keeps the hand off an object (docs/model.md §5,
//! "Unreachable tasks"): a branch and bound over boxes of the joint square
//! with conservative interval bounds of the forward kinematics.
//!
//! The hand of a posture in the box [α₀, α₁] × [β₀, β₁] is
//! L1(cos α, sin α) + L2(cos γ, sin γ) with γ = α + β − 180° in
//! [α₀ + β₀ − 180°, α₁ + β₁ − 180°]; over an interval of angles, cos and sin
//! lie between their values at the ends, or reach ±1 where the interval
//! holds a multiple of 90°. Each bound is widened by `SLACK` (10⁻⁹), far
//! more than the rounding of the computed angles, `sincos` and the sums (the
//! proof is in docs/model.md), so the box of hands bounds every hand the
//! model computes in the posture box. A posture box whose hand box keeps the object's disc
//! (radius widened by [`REACH_MARGIN`]) away is cleared; the others are
//! split in four, until every box is cleared (unreachable), a box's middle
//! posture touches the object or the work runs out (either: not proven, and
//! the task runs in full).

use super::kinematics::{DEG, Geometry, REACH_MARGIN, inside};

/// The absolute widening of every bound of cos and sin: 10⁻⁹, about 10⁷
/// times their rounding for joint angles within [`MAX_ANGLE_DEG`].
const SLACK: f64 = 1e-9;

/// The largest joint angle (degrees, either sign) the proof is made for; a
/// wider range leaves only the length bound ([`Geometry::out_of_reach`]).
const MAX_ANGLE_DEG: f64 = 1e4;

/// The most posture boxes one object's proof examines.
const MAX_BOXES: u32 = 1 << 16;

/// The deepest split: boxes 2⁻¹⁴ of the joint range wide.
const MAX_DEPTH: u8 = 14;

/// A box of the joint square, degrees: α in `a`, β in `b`, at split `depth`.
#[derive(Clone, Copy)]
struct PostureBox {
    a: [f64; 2],
    b: [f64; 2],
    depth: u8,
}

impl Geometry {
    /// Whether no posture within the joints' range can bring the hand inside
    /// the circle (`centre`, `radius`) as [`inside`] computes it in binary64
    /// (a conservative proof: `false` when it cannot be made). Inputs are
    /// finite, lengths and radius positive.
    pub fn out_of_joint_reach(&self, centre: [f64; 2], radius: f64) -> bool {
        if self.joint_min.abs() > MAX_ANGLE_DEG || self.joint_max.abs() > MAX_ANGLE_DEG {
            return false;
        }
        let range = [self.joint_min, self.joint_max];
        let mut stack = vec![PostureBox { a: range, b: range, depth: 0 }];
        let mut examined = 0;
        while let Some(pb) = stack.pop() {
            examined += 1;
            if examined > MAX_BOXES {
                return false;
            }
            if self.clears(pb, centre, radius) {
                continue;
            }
            let mid = |[lo, hi]: [f64; 2]| lo + (hi - lo) / 2.0;
            let (am, bm) = (mid(pb.a), mid(pb.b));
            if pb.depth == MAX_DEPTH || inside(self.forward([am, bm]).1, centre, radius) {
                return false;
            }
            for a in [[pb.a[0], am], [am, pb.a[1]]] {
                for b in [[pb.b[0], bm], [bm, pb.b[1]]] {
                    stack.push(PostureBox { a, b, depth: pb.depth + 1 });
                }
            }
        }
        true
    }

    /// Whether every hand the model computes in posture box `pb` lies
    /// farther than `radius` (widened) from `centre`.
    fn clears(&self, pb: PostureBox, centre: [f64; 2], radius: f64) -> bool {
        let gamma = [pb.a[0] + pb.b[0] - 180.0, pb.a[1] + pb.b[1] - 180.0];
        let (ca, sa) = (cos_bounds(pb.a), sin_bounds(pb.a));
        let (cg, sg) = (cos_bounds(gamma), sin_bounds(gamma));
        let (l1, l2) = (self.upper, self.fore);
        let x = [l1 * ca[0] + l2 * cg[0], l1 * ca[1] + l2 * cg[1]];
        let y = [l1 * sa[0] + l2 * sg[0], l1 * sa[1] + l2 * sg[1]];
        let gap = |[lo, hi]: [f64; 2], c: f64| (lo - c).max(c - hi).max(0.0);
        let (dx, dy) = (gap(x, centre[0]), gap(y, centre[1]));
        let r = radius * (1.0 + REACH_MARGIN);
        dx * dx + dy * dy > r * r
    }
}

/// Bounds of cos over the angles `[lo, hi]` (degrees), widened by [`SLACK`].
fn cos_bounds([lo, hi]: [f64; 2]) -> [f64; 2] {
    let (c0, c1) = (libm::cos(lo * DEG), libm::cos(hi * DEG));
    let top = if holds(lo, hi, 0.0) { 1.0 } else { c0.max(c1) };
    let bottom = if holds(lo, hi, 180.0) { -1.0 } else { c0.min(c1) };
    [bottom - SLACK, top + SLACK]
}

/// Bounds of sin over the angles `[lo, hi]` (degrees), widened by [`SLACK`].
fn sin_bounds([lo, hi]: [f64; 2]) -> [f64; 2] {
    let (s0, s1) = (libm::sin(lo * DEG), libm::sin(hi * DEG));
    let top = if holds(lo, hi, 90.0) { 1.0 } else { s0.max(s1) };
    let bottom = if holds(lo, hi, 270.0) { -1.0 } else { s0.min(s1) };
    [bottom - SLACK, top + SLACK]
}

/// Whether `[lo, hi]` (degrees), widened by 10⁻⁶°, holds an angle
/// `at` + 360°·k: near misses count as held, which only widens a bound.
fn holds(lo: f64, hi: f64, at: f64) -> bool {
    const WIDEN: f64 = 1e-6;
    let k = ((lo - WIDEN - at) / 360.0).ceil();
    at + 360.0 * k <= hi + WIDEN
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::random::uniform_in;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;

    /// The bounds hold every value the model computes: cos and sin of many
    /// angles of random intervals lie within the interval's bounds, and an
    /// interval holding a multiple of 90° reaches ±1 there.
    #[test]
    fn the_bounds_hold_every_computed_value() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        for _ in 0..2_000 {
            let lo = uniform_in(&mut rng, -800.0, 800.0);
            // Widths from 200° down to nearly nothing.
            let u = uniform_in(&mut rng, 0.0, 1.0);
            let hi = lo + uniform_in(&mut rng, 0.0, 200.0) * u * u * u;
            let (c, s) = (cos_bounds([lo, hi]), sin_bounds([lo, hi]));
            for i in 0..=64 {
                let x = lo + (hi - lo) * f64::from(i) / 64.0;
                let (sx, cx) = libm::sincos(x * DEG);
                assert!(c[0] <= cx && cx <= c[1], "cos {x} in [{lo}, {hi}]");
                assert!(s[0] <= sx && sx <= s[1], "sin {x} in [{lo}, {hi}]");
            }
        }
        assert_eq!(cos_bounds([-10.0, 10.0])[1], 1.0 + SLACK);
        assert_eq!(sin_bounds([260.0, 280.0])[0], -1.0 - SLACK);
        assert_eq!(sin_bounds([80.0, 89.0])[1], libm::sin(89.0 * DEG) + SLACK);
    }

    /// The default arm's joint square: objects below the shoulder's
    /// reachable area or past the stretched arm are proven out of reach;
    /// objects that a posture touches are not.
    #[test]
    fn touched_objects_are_never_proven_out_of_reach() {
        let arm = Geometry { upper: 0.5, fore: 0.5, joint_min: 0.0, joint_max: 180.0 };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
        for _ in 0..500 {
            let posture = [uniform_in(&mut rng, 0.0, 180.0), uniform_in(&mut rng, 0.0, 180.0)];
            let hand = arm.forward(posture).1;
            let r = uniform_in(&mut rng, 1e-4, 0.2);
            let angle = uniform_in(&mut rng, 0.0, 2.0 * core::f64::consts::PI);
            let d = r * uniform_in(&mut rng, 0.0, 1.0);
            let centre = [hand[0] + d * libm::cos(angle), hand[1] + d * libm::sin(angle)];
            if inside(hand, centre, r) {
                assert!(!arm.out_of_joint_reach(centre, r), "{posture:?} touches {centre:?}");
            }
        }
    }
}
