use bevy_ecs::component::Component;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The replication's training stream and evaluation key (docs/model.md §2, §7).
#[derive(Component, Clone, Debug)]
pub struct Streams {
    /// Training: task choice, start posture, exploration noise, ρ draws.
    pub train: Xoshiro256PlusPlus,
    /// The key of the evaluation trials' streams
    /// ([`crate::model::random::eval_stream`]): a constant of the replication.
    pub eval_key: u64,
}
