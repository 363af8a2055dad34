//! `select`: at a trial's start, the task choice and the start posture
//! (docs/model.md §2 draw order: u for the choice, then α and β if the start is random).

use crate::components::{
    Arm, Competence, Exchange, Experts, Model, Outbox, SelectionRule, Selector, Streams, TrialPhase,
    TrialState,
};
use crate::model::random::uniform;
use crate::model::softmax::{choose, probabilities};
use crate::params::StartPosture;
use crate::trial_end::move_record;
use bevy_ecs::prelude::*;

/// Starts a trial for every replication between trials: chooses the task,
/// sets the start posture, and computes V(s₀) fresh (φ(s₀) of the fixed
/// start posture is the model's, computed once).
pub fn select(
    model: Res<Model>,
    exchange: Res<Exchange>,
    mut q: Query<(
        &mut TrialState,
        &mut Arm,
        &mut Competence,
        &mut Outbox,
        &Experts,
        &Selector,
        &mut Streams,
    )>,
) {
    q.iter_mut().for_each(
        |(mut trial, mut arm, mut competence, mut outbox, experts, selector, mut streams)| {
            if trial.phase == TrialPhase::Between {
                select_one(
                    &model,
                    &exchange,
                    &mut trial,
                    &mut arm,
                    &mut competence,
                    &mut outbox,
                    selector,
                    &mut streams,
                    true,
                );
                let task = trial.task as usize;
                trial.value = experts.0[task].value(&trial.phi);
            }
        },
    );
}

/// Starts the next trial of one replication between trials: task, start
/// posture, φ(s₀) (a fixed start's only with `fixed_phi`: the lockstep form
/// reads the model's and writes the component's when it copies a lane back);
/// the caller sets V(s₀) from the selected expert (the component's, or in
/// the lockstep form the lane's when it is newer).
#[allow(clippy::too_many_arguments)]
pub(crate) fn select_one(
    model: &Model,
    exchange: &Exchange,
    trial: &mut TrialState,
    arm: &mut Arm,
    competence: &mut Competence,
    outbox: &mut Outbox,
    selector: &Selector,
    streams: &mut Streams,
    fixed_phi: bool,
) {
    let n = model.n_tasks;
    let task = match selector.rule {
        SelectionRule::Softmax => {
            let p = probabilities(&selector.k, n, model.tau);
            choose(&p[..n], uniform(&mut streams.train))
        }
        SelectionRule::Uniform => ((n as f64 * uniform(&mut streams.train)) as usize).min(n - 1),
        SelectionRule::Fixed(t) => t as usize,
    };
    let angles = model.start_posture(model.start, &mut streams.train);
    if model.start == StartPosture::Fixed {
        let s = &model.start_state;
        *arm = Arm { angles, elbow: s.elbow, hand: s.hand };
        if fixed_phi {
            trial.phi = s.phi;
        }
    } else {
        let (elbow, hand) = model.geometry.forward(angles);
        *arm = Arm { angles, elbow, hand };
        model.state_rbf.features_into(angles[0], angles[1], &mut trial.phi);
    }
    trial.task = task as u8;
    trial.moves = 0;
    trial.phase = TrialPhase::Moving;
    competence.window_trials[task] += 1;
    let index = competence.trials_done + 1;
    if exchange.records_moves_of(index) {
        exchange.record_move(outbox, move_record(trial, arm, index, competence.moves_done));
    }
}
