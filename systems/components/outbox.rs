use crate::records::{EvalRecord, MoveRecord, TrialRecord};
use bevy_ecs::component::Component;

/// Records waiting for the application to drain them (in replication order).
/// Capacity is kept across drains, so steady state allocates nothing.
#[derive(Component, Clone, Debug, Default)]
pub struct Outbox {
    /// Evaluations not yet drained.
    pub evals: Vec<EvalRecord>,
    /// Trials not yet drained (only when trial records are asked for).
    pub trials: Vec<TrialRecord>,
    /// Moves of sampled trials not yet drained (only when move records are asked for).
    pub moves: Vec<MoveRecord>,
}
