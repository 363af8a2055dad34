//! `td_update`: TD(0) for the selected expert (SPEC §2). V(s') is computed
//! with the weights before the update and carried as the next move's V(s);
//! after a contact V(s') = 0; at the time-out it is bootstrapped as usual.

use crate::components::{Experts, Model, Parallelism, TrialPhase, TrialState};
use crate::model::expert::td_error;
use bevy_ecs::prelude::*;

/// Updates the selected expert's critic and actor from this move's δ.
pub fn td_update(
    parallel: Res<Parallelism>,
    model: Res<Model>,
    mut q: Query<(&mut TrialState, &mut Experts)>,
) {
    let model = &*model;
    crate::each_replication!(parallel, q, |(mut trial, mut experts)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let trial = &mut *trial;
        let expert = &mut experts.0[trial.task as usize];
        let next_value = if trial.contact { 0.0 } else { expert.value(&trial.phi_next) };
        let reward = if trial.touched { 1.0 } else { 0.0 };
        let delta = td_error(reward, model.rates.gamma, next_value, trial.value);
        expert.learn(&trial.phi, delta, &trial.action, &model.rates);
        trial.value = next_value;
    });
}
