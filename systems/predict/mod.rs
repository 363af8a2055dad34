//! `predict`: the per-move step and update of the condition's predictor
//! (docs/model.md §4), one system per predictor kind, each on its own component type.
//! The Task Predictor has no per-move work: it predicts at the trial's start
//! and learns at its end (`trial_end`).

mod common;
mod sap;
mod sap_td;
mod sp;
mod sp_td;

use bevy_ecs::schedule::{IntoScheduleConfigs, ScheduleConfigs};
use bevy_ecs::system::ScheduleSystem;

/// The predictor systems, chained (each touches only its own kind's
/// entities, so the chain fixes an order that never matters).
pub(crate) fn systems() -> ScheduleConfigs<ScheduleSystem> {
    (sp::sp, sap::sap, sp_td::sp_td, sap_td::sap_td).chain()
}

#[cfg(test)]
mod tests {
    //! Each predictor system alone on one entity, against hand-computed updates.
    use super::common::state_action;
    use super::*;
    use crate::components::NXI;
    use crate::components::{
        Experts, Model, SapTdPredictor, SpPredictor, SpTdPredictor, TrialPhase, TrialState,
    };
    use crate::model::MAX_TASKS;
    use crate::model::rbf::NF;
    use crate::params::Params;
    use bevy_ecs::system::RunSystemOnce;
    use bevy_ecs::world::World;

    fn world() -> World {
        let mut w = World::new();
        w.insert_resource(Model::new(&Params::default()));
        w
    }

    fn moving(task: u8) -> TrialState {
        let mut t = TrialState { phase: TrialPhase::Moving, task, ..Default::default() };
        t.phi[0] = 0.5;
        t.phi[5] = 0.25;
        t.phi_next[7] = 0.5;
        t
    }

    #[test]
    fn sp_predicts_then_learns_towards_the_touch() {
        let mut w = world();
        let mut trial = moving(1);
        trial.contact = true;
        trial.touched = true;
        let mut pred = SpPredictor { lr: 0.1, w: [[0.0; NF]; MAX_TASKS] };
        pred.w[1][0] = 0.2;
        let e = w.spawn((trial, pred)).id();
        w.run_system_once(sp::sp).unwrap();
        // y = 0.2·0.5 = 0.1; c = 0.1·(1 − 0.1) = 0.09.
        let t = w.get::<TrialState>(e).unwrap();
        assert!((t.prediction - 0.1).abs() < 1e-15);
        let p = w.get::<SpPredictor>(e).unwrap();
        assert!((p.w[1][0] - (0.2 + 0.09 * 0.5)).abs() < 1e-15);
        assert!((p.w[1][5] - 0.09 * 0.25).abs() < 1e-15);
        assert_eq!(p.w[0], [0.0; NF]);
    }

    #[test]
    fn sp_td_bootstraps_from_the_next_state_and_caches_it() {
        let mut w = world();
        let mut pred = SpTdPredictor { lr: 0.1, w: [[0.0; NF]; MAX_TASKS], y: 0.0 };
        pred.w[0][0] = 0.4; // y(s) = 0.2
        pred.w[0][7] = 0.6; // y(s') = 0.3
        let e = w.spawn((moving(0), pred)).id();
        w.run_system_once(sp_td::sp_td).unwrap();
        // target = 0.99·0.3; c = 0.1·(0.297 − 0.2) = 0.0097.
        let p = w.get::<SpTdPredictor>(e).unwrap();
        let c = 0.1 * (0.99 * 0.3 - 0.2);
        assert!((p.w[0][0] - (0.4 + c * 0.5)).abs() < 1e-15);
        assert!((p.w[0][7] - 0.6).abs() < 1e-15, "φ(s) is zero there");
        assert!((p.y - 0.3).abs() < 1e-15, "y(s') is cached for the next move");
        assert!((w.get::<TrialState>(e).unwrap().prediction - 0.2).abs() < 1e-15);
        // Next move: the cached y is reused even though the weights moved;
        // a failed contact has target 0.
        let mut t = w.get_mut::<TrialState>(e).unwrap();
        t.moves = 1;
        t.contact = true;
        w.run_system_once(sp_td::sp_td).unwrap();
        let p = w.get::<SpTdPredictor>(e).unwrap();
        let c2 = 0.1 * (0.0 - 0.3);
        assert!((p.w[0][0] - (0.4 + c * 0.5 + c2 * 0.5)).abs() < 1e-15);
        assert!((w.get::<TrialState>(e).unwrap().prediction - 0.3).abs() < 1e-15);
    }

    #[test]
    fn sap_td_defers_each_update_to_the_next_move() {
        let mut w = world();
        let model = Model::new(&Params::default());
        let pred = SapTdPredictor {
            lr: 0.5,
            w: [[0.0; NXI]; MAX_TASKS],
            pending: [0.0; NXI],
            pending_y: 0.0,
            has_pending: false,
        };
        let e = w.spawn((moving(2), pred, Experts::default())).id();
        // Move 1: weights zero, y = 0, no contact, not the end: only pending.
        w.run_system_once(sap_td::sap_td).unwrap();
        let p = w.get::<SapTdPredictor>(e).unwrap();
        assert!(p.has_pending && p.pending_y == 0.0 && p.w[2] == [0.0; NXI]);
        let xi1 = state_action(&model, &moving(2).phi, [0.0; 2]);
        assert_eq!(p.pending, xi1);
        // Move 2 touches: first the pending update with target γ_p·y₂ = 0
        // (y₂ = 0), then the touch update towards 1 with c = 0.5·(1 − 0).
        let mut t = w.get_mut::<TrialState>(e).unwrap();
        t.moves = 1;
        t.contact = true;
        t.touched = true;
        w.run_system_once(sap_td::sap_td).unwrap();
        let p = w.get::<SapTdPredictor>(e).unwrap();
        assert!(!p.has_pending);
        for (i, (w, x)) in p.w[2].iter().zip(&xi1).enumerate() {
            assert_eq!(*w, 0.5 * x, "input {i}");
        }
    }

    #[test]
    fn state_action_input_is_state_then_move_features() {
        let model = Model::new(&Params::default());
        let mut phi = [0.0; NF];
        phi[3] = 1.0;
        let xi = state_action(&model, &phi, [-25.0, 25.0]);
        assert_eq!(&xi[..NF], &phi[..]);
        // Δ = (−25°, 25°) sits on the move grid's corner centre (row 0, column 9).
        assert_eq!(xi[NF + 9], 1.0);
        assert!(xi[NF + 90] < 1e-30);
    }
}
