//! `reward`: the touch test of the selected object after the move; with
//! ρ < 1, one training uniform decides whether the touch succeeds (SPEC §4).

use crate::components::{Arm, Model, Parallelism, Streams, TrialPhase, TrialState};
use crate::model::random::uniform;
use bevy_ecs::prelude::*;

/// Sets contact, success and the end of the trial.
pub fn reward(
    parallel: Res<Parallelism>,
    model: Res<Model>,
    mut q: Query<(&mut TrialState, &Arm, &mut Streams)>,
) {
    let model = &*model;
    crate::each_replication!(parallel, q, |(mut trial, arm, mut streams)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let contact = model.touches(arm.hand, trial.task as usize);
        let touched = contact
            && (model.touch_probability >= 1.0 || uniform(&mut streams.train) < model.touch_probability);
        trial.contact = contact;
        trial.touched = touched;
        trial.ended = contact || trial.moves + 1 >= model.max_moves;
    });
}
