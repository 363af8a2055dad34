//! `td_update`: TD(0) for the selected expert (docs/model.md §2). V(s') is computed
//! with the weights before the update and carried as the next move's V(s);
//! after a contact V(s') = 0; at the time-out it is bootstrapped as usual
//! (or 0 with `expert.timeout = "terminal"`).

use crate::components::{Experts, Model, TrialPhase, TrialState};
use crate::model::expert::td_error;
use bevy_ecs::prelude::*;

/// Updates the selected expert's critic and actor from this move's δ.
pub fn td_update(model: Res<Model>, mut q: Query<(&mut TrialState, &mut Experts)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, mut experts)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let trial = &mut *trial;
        let expert = &mut experts.0[trial.task as usize];
        let terminal = trial.contact || (model.timeout_terminal && trial.ended);
        let next_value = if terminal { 0.0 } else { expert.value(&trial.phi_next) };
        let reward = if trial.touched { 1.0 } else { 0.0 };
        let delta = td_error(reward, model.rates.gamma, next_value, trial.value);
        expert.learn(&trial.phi, delta, &trial.action, &model.rates);
        trial.value = next_value;
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Params, TimeoutRule};
    use bevy_ecs::system::RunSystemOnce;

    /// One time-out move (no contact, the trial's last) from V(s) = 0.5 to a
    /// state the critic values at 0.25; returns the critic weight of φ(s).
    fn time_out(rule: TimeoutRule) -> f64 {
        let mut params = Params::default();
        params.expert.timeout = rule;
        let mut w = World::new();
        w.insert_resource(Model::new(&params));
        let mut trial = TrialState {
            phase: TrialPhase::Moving,
            moves: 19,
            ended: true,
            value: 0.5,
            ..Default::default()
        };
        trial.phi[0] = 1.0;
        trial.phi_next[1] = 1.0;
        let mut experts = Experts::default();
        experts.0[0].critic[1] = 0.25;
        let e = w.spawn((trial, experts)).id();
        w.run_system_once(td_update).unwrap();
        w.get::<Experts>(e).unwrap().0[0].critic[0]
    }

    #[test]
    fn the_time_out_bootstraps_by_default_and_is_terminal_on_request() {
        // Bootstrap: δ = 0 + 0.9·0.25 − 0.5; terminal: δ = 0 − 0.5.
        assert_eq!(time_out(TimeoutRule::Bootstrap), 0.08 * (0.9 * 0.25 - 0.5));
        assert_eq!(time_out(TimeoutRule::Terminal), 0.08 * (0.0 - 0.5));
    }
}
