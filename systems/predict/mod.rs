//! `predict`: the per-move step and update of the condition's predictor
//! (docs/model.md §4), one system per predictor kind, each on its own component type.
//! The Task Predictor has no per-move work: it predicts at the trial's start
//! and learns at its end (`trial_end`).

mod common;
mod sap;
mod sap_td;
mod sp;
mod sp_td;

pub(crate) use common::state_action;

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

#[cfg(test)]
mod reading_tests {
    //! The readings of docs/model.md §4 (`predictor.state`, `target`,
    //! `signal`) on one entity, against hand-computed values.
    use super::*;
    use crate::components::{Model, SpPredictor, TrialPhase, TrialState, TrialTrace};
    use crate::model::MAX_TASKS;
    use crate::model::rbf::NF;
    use crate::params::{Params, PredictorSignal, PredictorState, PredictorTarget};
    use bevy_ecs::system::RunSystemOnce;
    use bevy_ecs::world::World;

    fn world(f: impl FnOnce(&mut Params)) -> World {
        let mut p = Params::default();
        f(&mut p);
        p.validate().unwrap();
        let mut w = World::new();
        w.insert_resource(Model::new(&p));
        w
    }

    /// Move `moves` of a trial of task 1 with φ(s)[i] = 0.5 and φ(s′)[j] = 0.5.
    fn moving(moves: u32, i: usize, j: usize, touched: bool) -> TrialState {
        let mut t = TrialState { phase: TrialPhase::Moving, task: 1, moves, ..Default::default() };
        t.phi[i] = 0.5;
        t.phi_next[j] = 0.5;
        (t.contact, t.touched, t.ended) = (touched, touched, touched);
        t
    }

    fn sp(lr: f64, weights: &[(usize, f64)]) -> SpPredictor {
        let mut p = SpPredictor { lr, w: [[0.0; NF]; MAX_TASKS] };
        weights.iter().for_each(|&(i, x)| p.w[1][i] = x);
        p
    }

    #[test]
    fn sp_reads_the_state_the_move_reaches() {
        let mut w = world(|p| p.predictor.state = PredictorState::Reached);
        let e = w.spawn((moving(0, 0, 7, true), sp(0.1, &[(0, 0.8), (7, 0.2)]))).id();
        w.run_system_once(sp::sp).unwrap();
        // y = 0.2·0.5 (φ(s′)); c = 0.1·(1 − 0.1), on φ(s′) only.
        assert_eq!(w.get::<TrialState>(e).unwrap().prediction, 0.2 * 0.5);
        let p = w.get::<SpPredictor>(e).unwrap();
        assert_eq!(p.w[1][7], 0.2 + 0.1 * (1.0 - 0.1) * 0.5);
        assert_eq!(p.w[1][0], 0.8, "φ(s) is not the input");
    }

    #[test]
    fn the_trial_target_learns_every_move_towards_the_trials_outcome() {
        let mut w = world(|p| p.predictor.target = PredictorTarget::Trial);
        let e = w.spawn((moving(0, 0, 0, false), sp(0.1, &[(0, 0.4), (3, 0.6)]), TrialTrace::default())).id();
        w.run_system_once(sp::sp).unwrap();
        // Move 0 misses: y₀ = 0.2, learned towards 0 for now; trace = φ(s₀).
        let w0 = 0.4 + 0.1 * (0.0 - 0.2) * 0.5;
        assert_eq!(w.get::<SpPredictor>(e).unwrap().w[1][0], w0);
        assert_eq!(w.get::<TrialTrace>(e).unwrap().0[0], 0.5);
        // Move 1 touches from another state: y₁ = 0.3; then the whole trial
        // learns towards 1: w += 0.1·trace, so each input got 0.1·(1 − y).
        *w.get_mut::<TrialState>(e).unwrap() = moving(1, 3, 3, true);
        w.run_system_once(sp::sp).unwrap();
        let trace = &w.get::<TrialTrace>(e).unwrap().0;
        assert_eq!((trace[0], trace[3]), (0.5, 0.5));
        assert_eq!(w.get::<TrialState>(e).unwrap().prediction, 0.3);
        let p = w.get::<SpPredictor>(e).unwrap();
        assert_eq!(p.w[1][0], w0 + 0.1 * 0.5);
        assert_eq!(p.w[1][3], 0.6 + 0.1 * (0.0 - 0.3) * 0.5 + 0.1 * 0.5);
        assert!((p.w[1][0] - (0.4 + 0.1 * (1.0 - 0.2) * 0.5)).abs() < 1e-15);
    }

    #[test]
    fn mean_error_sums_the_moves_errors_and_first_keeps_the_first_prediction() {
        for signal in [PredictorSignal::MeanError, PredictorSignal::First] {
            let mut w = world(|p| p.predictor.signal = signal);
            let mut first = moving(0, 0, 0, false);
            first.error = 7.0;
            let e = w.spawn((first, sp(0.0, &[(0, 0.4), (3, 0.6)]))).id();
            w.run_system_once(sp::sp).unwrap();
            *w.get_mut::<TrialState>(e).unwrap() =
                TrialState { error: 0.2, prediction: 0.2, ..moving(1, 3, 3, true) };
            w.run_system_once(sp::sp).unwrap();
            let t = w.get::<TrialState>(e).unwrap();
            match signal {
                // |0 − 0.2| (the stale 7 is dropped at the first move), then |1 − 0.3|.
                PredictorSignal::MeanError => assert_eq!((t.error, t.prediction), (0.2 + 0.7, 0.3)),
                _ => assert_eq!((t.error, t.prediction), (0.2, 0.2)),
            }
            if signal == PredictorSignal::MeanError {
                let mut w2 = world(|p| p.predictor.signal = signal);
                let e2 = w2.spawn((moving(0, 0, 0, false), sp(0.0, &[(0, 0.4)]))).id();
                w2.get_mut::<TrialState>(e2).unwrap().error = 7.0;
                w2.run_system_once(sp::sp).unwrap();
                assert_eq!(w2.get::<TrialState>(e2).unwrap().error, 0.2);
            }
        }
    }
}
