use bevy_ecs::component::Component;

/// The arm's posture (docs/model.md §1): joint angles in degrees and the positions they give.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Arm {
    /// (α, β) in degrees.
    pub angles: [f64; 2],
    /// Elbow position.
    pub elbow: [f64; 2],
    /// Hand position.
    pub hand: [f64; 2],
}
