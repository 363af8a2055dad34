//! `reward`: the touch test of the selected object after the move; with
//! ρ < 1, one training uniform decides whether the touch succeeds (docs/model.md §4).

use crate::components::{Arm, Model, Streams, TrialPhase, TrialState};
use crate::model::random::uniform;
use bevy_ecs::prelude::*;

/// Sets contact, success and the end of the trial.
pub fn reward(model: Res<Model>, mut q: Query<(&mut TrialState, &Arm, &mut Streams)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, arm, mut streams)| {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::random::{streams, uniform};
    use crate::params::Params;
    use bevy_ecs::system::RunSystemOnce;

    /// Runs `reward` once with the hand on object 0 (contact) or away, and ρ.
    fn reward_once(rho: f64, contact: bool) -> (TrialState, Streams) {
        let mut params = Params::default();
        params.environment.touch_probability = rho;
        let mut w = World::new();
        w.insert_resource(Model::new(&params));
        let hand = if contact { [0.25, 0.65] } else { [0.5, 0.5] };
        let arm = Arm { hand, ..Default::default() };
        let (train, eval_key) = streams(9);
        let trial = TrialState { phase: TrialPhase::Moving, task: 0, moves: 3, ..Default::default() };
        let e = w.spawn((trial, arm, Streams { train, eval_key })).id();
        w.run_system_once(reward).unwrap();
        (w.get::<TrialState>(e).unwrap().clone(), w.get::<Streams>(e).unwrap().clone())
    }

    #[test]
    fn with_rho_one_a_contact_succeeds_without_a_draw() {
        let (t, s) = reward_once(1.0, true);
        assert!(t.contact && t.touched && t.ended);
        assert_eq!(uniform(&mut s.train.clone()), uniform(&mut streams(9).0), "no draw");
    }

    #[test]
    fn with_rho_below_one_a_contact_draws_one_training_uniform() {
        let mut fresh = streams(9).0;
        let u = uniform(&mut fresh);
        // ρ just above and just below the draw: success iff u < ρ.
        let (above, s) = reward_once(u + 1e-9, true);
        assert!(above.contact && above.touched && above.ended);
        assert_eq!(uniform(&mut s.train.clone()), uniform(&mut fresh.clone()), "exactly one draw");
        let (below, _) = reward_once(u, true);
        assert!(below.contact && !below.touched && below.ended, "a failed touch still ends the trial");
        // No contact: no draw, no end before the time-out.
        let (miss, s) = reward_once(0.5, false);
        assert!(!miss.contact && !miss.touched && !miss.ended);
        assert_eq!(uniform(&mut s.train.clone()), uniform(&mut streams(9).0));
    }
}
