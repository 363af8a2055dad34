//! `act`: the selected expert's actor, the exploration noise (q₁ then q₂ from
//! the training stream), the move and the joint clamp (docs/model.md §2).

use crate::components::{Arm, Experts, Model, Streams, TrialPhase, TrialState};
use bevy_ecs::prelude::*;

/// Makes one move for every replication inside a trial.
pub fn act(model: Res<Model>, mut q: Query<(&mut TrialState, &mut Arm, &Experts, &mut Streams)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, mut arm, experts, mut streams)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let trial = &mut *trial;
        let (action, step) = model.explore(&experts.0[trial.task as usize], &trial.phi, &mut streams.train);
        trial.action = action;
        trial.delta = step;
        model.geometry.apply_move(&mut arm.angles, step);
    });
}
