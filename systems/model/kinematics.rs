//! Planar two-joint arm kinematics (docs/model.md §1).
//!
//! Angles are in degrees: α (shoulder, from the +x axis) and β (elbow,
//! interior angle, 180° = straight). elbow = L1(cos α, sin α);
//! hand = elbow + L2(cos(α+β−180°), sin(α+β−180°)).

/// Degrees to radians.
pub const DEG: f64 = core::f64::consts::PI / 180.0;

/// The relative margin of [`Geometry::out_of_reach`]: 10⁻⁹, about 10⁶
/// times the rounding error it must cover.
pub const REACH_MARGIN: f64 = 1e-9;

/// The arm's fixed geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Upper-arm length L1.
    pub upper: f64,
    /// Forearm length L2.
    pub fore: f64,
    /// Lowest joint angle, degrees (both joints).
    pub joint_min: f64,
    /// Highest joint angle, degrees (both joints).
    pub joint_max: f64,
}

impl Geometry {
    /// Elbow and hand positions for the joint angles `deg` = (α, β).
    #[inline]
    pub fn forward(&self, deg: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        // sincos shares the argument reduction: the bits of sin and cos (tested below).
        let (sa, ca) = libm::sincos(deg[0] * DEG);
        let elbow = [self.upper * ca, self.upper * sa];
        let (sg, cg) = libm::sincos((deg[0] + deg[1] - 180.0) * DEG);
        let hand = [elbow[0] + self.fore * cg, elbow[1] + self.fore * sg];
        (elbow, hand)
    }

    /// Whether no posture can bring the hand inside the circle (`centre`,
    /// `radius`) as [`inside`] computes it in binary64: the centre lies
    /// farther from the shoulder than L1 + L2 + radius by a relative margin
    /// of [`REACH_MARGIN`], far above the rounding of either side
    /// (docs/model.md §5 gives the proof). Inputs are finite, lengths and
    /// radius positive.
    pub fn out_of_reach(&self, centre: [f64; 2], radius: f64) -> bool {
        let reach = (self.upper + self.fore + radius) * (1.0 + REACH_MARGIN);
        centre[0] * centre[0] + centre[1] * centre[1] > reach * reach
    }

    /// Adds the move `step` (degrees) to `deg` and clamps both joints to the range.
    #[inline]
    pub fn apply_move(&self, deg: &mut [f64; 2], step: [f64; 2]) {
        for (angle, d) in deg.iter_mut().zip(step) {
            *angle = (*angle + d).clamp(self.joint_min, self.joint_max);
        }
    }
}

/// Whether `point` lies within the circle (`centre`, `radius`): distance ≤ radius,
/// compared as squares.
#[inline]
pub fn inside(point: [f64; 2], centre: [f64; 2], radius: f64) -> bool {
    let dx = point[0] - centre[0];
    let dy = point[1] - centre[1];
    dx * dx + dy * dy <= radius * radius
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARM: Geometry = Geometry { upper: 0.5, fore: 0.5, joint_min: 0.0, joint_max: 180.0 };

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
    }

    #[test]
    fn start_posture_puts_the_hand_at_half_half() {
        let (elbow, hand) = ARM.forward([90.0, 90.0]);
        assert!(close(elbow, [0.0, 0.5]));
        assert!(close(hand, [0.5, 0.5]));
    }

    #[test]
    fn straight_and_folded_arms() {
        assert!(close(ARM.forward([0.0, 180.0]).1, [1.0, 0.0]));
        assert!(close(ARM.forward([180.0, 180.0]).1, [-1.0, 0.0]));
        assert!(close(ARM.forward([30.0, 0.0]).1, [0.0, 0.0]));
        // α = 0, β = 90: elbow (0.5, 0), forearm pointing down.
        assert!(close(ARM.forward([0.0, 90.0]).1, [0.5, -0.5]));
    }

    #[test]
    fn sincos_equals_separate_sin_and_cos() {
        // forward() uses libm::sincos; it must give the bits of sin and cos.
        for i in 0..=20_000 {
            let x = (i as f64 * 0.0137 - 137.0) * DEG;
            let (s, c) = libm::sincos(x);
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (libm::sin(x).to_bits(), libm::cos(x).to_bits()),
                "x = {x}"
            );
        }
    }

    #[test]
    fn moves_are_clamped_to_the_joint_square() {
        let mut deg = [5.0, 170.0];
        ARM.apply_move(&mut deg, [-20.0, 25.0]);
        assert_eq!(deg, [0.0, 180.0]);
        ARM.apply_move(&mut deg, [12.5, -0.5]);
        assert_eq!(deg, [12.5, 179.5]);
    }

    #[test]
    fn touch_is_distance_at_most_radius() {
        assert!(inside([0.3, 0.4], [0.0, 0.0], 0.5));
        assert!(!inside([0.3, 0.41], [0.0, 0.0], 0.5));
    }
}
