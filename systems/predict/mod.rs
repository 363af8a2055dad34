//! `predict`: the per-move step and update of the condition's predictor
//! (SPEC §4), one system per predictor kind, each on its own component type.
//! The Task Predictor has no per-move work: it predicts at the trial's start
//! and learns at its end (`trial_end`).

mod sap;
mod sap_td;
mod sp;
mod sp_td;

use crate::components::NXI;
use crate::model::rbf::NF;
use bevy_ecs::schedule::{IntoScheduleConfigs, ScheduleConfigs};
use bevy_ecs::system::ScheduleSystem;

/// The predictor systems, chained (each touches only its own kind's
/// entities, so the chain fixes an order that never matters).
pub(crate) fn systems() -> ScheduleConfigs<ScheduleSystem> {
    (sp::sp, sap::sap, sp_td::sp_td, sap_td::sap_td).chain()
}

/// The state-action input [φ(s); ψ(Δ)] for features `phi` and move `step`.
#[inline]
fn state_action(model: &crate::components::Model, phi: &[f64; NF], step: [f64; 2]) -> [f64; NXI] {
    let mut xi = [0.0; NXI];
    let (state, action) = xi.split_at_mut(NF);
    state.copy_from_slice(phi);
    let action: &mut [f64; NF] = action.try_into().expect("NXI = 2 NF");
    model.move_rbf.features_into(step[0], step[1], action);
    xi
}

/// 1 for a success, 0 otherwise.
#[inline]
fn outcome(touched: bool) -> f64 {
    if touched { 1.0 } else { 0.0 }
}
