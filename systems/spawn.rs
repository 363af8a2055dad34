//! Building a replication entity with the components of its role.

use crate::components::Model;
use crate::components::{
    Arm, Competence, Experts, NXI, Outbox, ReplicaId, SapPredictor, SapTdPredictor, SelectionRule, Selector,
    SpPredictor, SpTdPredictor, Streams, TpPiPredictor, TpPredictor, TrialState, TrialTrace,
};
use crate::condition::Condition;
use crate::model::MAX_TASKS;
use crate::model::random::{replication_seed, streams, uniform_in};
use crate::model::rbf::NF;
use bevy_ecs::entity::Entity;
use bevy_ecs::world::World;
use rand_xoshiro::Xoshiro256PlusPlus;

/// What a replication learns under.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Role {
    /// A condition of the experiment, with its predictor learning rate η_p
    /// (ignored by `random`).
    Condition(Condition, f64),
    /// A lone expert trained only on this task (calibration, docs/model.md §1).
    LoneExpert(u8),
}

/// Everything that names and sizes one replication.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplicationInit {
    /// The replication's index within its cell (what results and logs call
    /// `replication`; with the cell and the master seed it names the seed).
    pub id: u32,
    /// The replication's seed (docs/model.md §7).
    pub seed: u64,
    /// Condition or lone expert.
    pub role: Role,
    /// Training trials of the run.
    pub trials: u64,
    /// Stop at the first evaluation meeting the criterion.
    pub stop_at_criterion: bool,
}

/// The init of replication `k` of one cell (condition, η_p), seeded by
/// (master seed, condition, η_p, index) alone (docs/model.md §7), so a
/// replication's run does not depend on which others run beside it.
pub fn cell_init(condition: Condition, lr: f64, k: u32, trials: u64, master: u64) -> ReplicationInit {
    ReplicationInit {
        id: k,
        seed: replication_seed(master, condition.name(), lr, k),
        role: Role::Condition(condition, lr),
        trials,
        stop_at_criterion: false,
    }
}

/// The experts' initial weights: all zero when `half_width` is 0 (no draw);
/// else every weight drawn from U[−w, w) on `train`, expert by expert, in the
/// order critic, actor row 0, actor row 1, biases.
pub fn initial_experts(half_width: f64, train: &mut Xoshiro256PlusPlus) -> Experts {
    let mut experts = Experts::default();
    if half_width > 0.0 {
        for e in &mut experts.0 {
            let weights = e.critic.iter_mut().chain(e.actor.as_flattened_mut()).chain(e.bias.iter_mut());
            for w in weights {
                *w = uniform_in(train, -half_width, half_width);
            }
        }
    }
    experts
}

/// Spawns one replication entity with all-zero weights and the trial-0
/// evaluation due.
pub fn spawn_replication(world: &mut World, init: &ReplicationInit) -> Entity {
    let (mut train, eval_key) = streams(init.seed);
    let model = world.get_resource::<Model>();
    let half_width = model.map_or(0.0, |m| m.init_half_width);
    let trial_target = model.is_some_and(|m| m.trial_target);
    let experts = initial_experts(half_width, &mut train);
    let rule = match init.role {
        Role::Condition(Condition::Random, _) => SelectionRule::Uniform,
        Role::Condition(..) => SelectionRule::Softmax,
        Role::LoneExpert(task) => SelectionRule::Fixed(task),
    };
    let mut entity = world.spawn((
        ReplicaId(init.id),
        Arm::default(),
        experts,
        Selector { k: [0.0; MAX_TASKS], rule },
        Streams { train, eval_key },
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
        if trial_target && matches!(condition, Condition::Sp | Condition::Sap) {
            entity.insert(TrialTrace::default());
        }
    }
    entity.id()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::random::uniform;

    #[test]
    fn zero_width_draws_nothing_and_a_positive_width_draws_every_weight_in_order() {
        let (mut train, _) = streams(5);
        assert_eq!(initial_experts(0.0, &mut train), Experts::default());
        assert_eq!(uniform(&mut train), uniform(&mut streams(5).0), "no draw at width 0");

        let (mut train, _) = streams(5);
        let experts = initial_experts(0.1, &mut train);
        let (mut reference, _) = streams(5);
        let first = uniform_in(&mut reference, -0.1, 0.1);
        assert_eq!(experts.0[0].critic[0], first, "the first draw is expert 0's first critic weight");
        let all: Vec<f64> = experts
            .0
            .iter()
            .flat_map(|e| e.critic.iter().chain(e.actor.as_flattened()).chain(&e.bias).copied())
            .collect();
        assert_eq!(all.len(), MAX_TASKS * (NF * 3 + 2));
        assert!(all.iter().all(|w| (-0.1..0.1).contains(w)));
        for _ in 1..all.len() {
            uniform(&mut reference);
        }
        assert_eq!(uniform(&mut train), uniform(&mut reference), "exactly one draw per weight");
    }
}
