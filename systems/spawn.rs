//! Building a replication entity with the components of its role.

use crate::components::{
    Arm, Competence, Experts, NXI, Outbox, ReplicaId, SapPredictor, SapTdPredictor, SelectionRule, Selector,
    SpPredictor, SpTdPredictor, Streams, TpPiPredictor, TpPredictor, TrialState,
};
use crate::condition::Condition;
use crate::model::MAX_TASKS;
use crate::model::random::streams;
use crate::model::rbf::NF;
use bevy_ecs::entity::Entity;
use bevy_ecs::world::World;

/// What a replication learns under.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Role {
    /// A condition of the experiment, with its predictor learning rate η_p
    /// (ignored by `random`).
    Condition(Condition, f64),
    /// A lone expert trained only on this task (calibration, SPEC §1).
    LoneExpert(u8),
}

/// Everything that names and sizes one replication.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplicationInit {
    /// Position in the world's list (the sort key).
    pub id: u32,
    /// The replication's seed (SPEC §7).
    pub seed: u64,
    /// Condition or lone expert.
    pub role: Role,
    /// Training trials of the run.
    pub trials: u64,
    /// Stop at the first evaluation meeting the criterion.
    pub stop_at_criterion: bool,
}

/// Spawns one replication entity with all-zero weights and the trial-0
/// evaluation due.
pub fn spawn_replication(world: &mut World, init: &ReplicationInit) -> Entity {
    let (train, eval) = streams(init.seed);
    let rule = match init.role {
        Role::Condition(Condition::Random, _) => SelectionRule::Uniform,
        Role::Condition(..) => SelectionRule::Softmax,
        Role::LoneExpert(task) => SelectionRule::Fixed(task),
    };
    let mut entity = world.spawn((
        ReplicaId(init.id),
        Arm::default(),
        Experts::default(),
        Selector { k: [0.0; MAX_TASKS], rule },
        Streams { train, eval },
        TrialState::default(),
        Competence::new(init.trials, init.stop_at_criterion),
        Outbox::default(),
    ));
    if let Role::Condition(condition, lr) = init.role {
        match condition {
            Condition::Tp => {
                entity.insert(TpPredictor { lr, u: [0.0; MAX_TASKS] });
            }
            Condition::Sp => {
                entity.insert(SpPredictor { lr, w: [[0.0; NF]; MAX_TASKS] });
            }
            Condition::Sap => {
                entity.insert(SapPredictor { lr, w: [[0.0; NXI]; MAX_TASKS] });
            }
            Condition::SpTd => {
                entity.insert(SpTdPredictor { lr, w: [[0.0; NF]; MAX_TASKS], y: 0.0 });
            }
            Condition::SapTd => {
                entity.insert(SapTdPredictor {
                    lr,
                    w: [[0.0; NXI]; MAX_TASKS],
                    pending: [0.0; NXI],
                    pending_y: 0.0,
                    has_pending: false,
                });
            }
            Condition::TpPi => {
                entity.insert(TpPiPredictor { lr, u: [0.0; MAX_TASKS], windows: Default::default() });
            }
            Condition::Random => {}
        }
    }
    entity.id()
}
