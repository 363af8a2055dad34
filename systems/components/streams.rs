use bevy_ecs::component::Component;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The replication's two random streams (docs/model.md §7).
#[derive(Component, Clone, Debug)]
pub struct Streams {
    /// Training: task choice, start posture, exploration noise, ρ draws.
    pub train: Xoshiro256PlusPlus,
    /// Evaluation: start posture and noise of evaluation trials.
    pub eval: Xoshiro256PlusPlus,
}
