use crate::model::MAX_TASKS;
use crate::model::expert::Expert;
use bevy_ecs::component::Component;

/// One actor-critic expert per task (docs/model.md §2), weights inline and contiguous
/// per expert so a move touches one block.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct Experts(pub [Expert; MAX_TASKS]);

impl Default for Experts {
    fn default() -> Self {
        Experts([Expert::default(); MAX_TASKS])
    }
}
