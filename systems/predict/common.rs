//! What the predictor systems share: the state-action input and the 0/1
//! outcome they learn towards.

use crate::components::NXI;
use crate::model::rbf::NF;

/// The state-action input [φ(s); ψ(Δ)] for features `phi` and move `step`.
#[inline]
pub(super) fn state_action(model: &crate::components::Model, phi: &[f64; NF], step: [f64; 2]) -> [f64; NXI] {
    let mut xi = [0.0; NXI];
    let (state, action) = xi.split_at_mut(NF);
    state.copy_from_slice(phi);
    let action: &mut [f64; NF] = action.try_into().expect("NXI = 2 NF");
    model.move_rbf.features_into(step[0], step[1], action);
    xi
}

/// 1 for a success, 0 otherwise.
#[inline]
pub(super) fn outcome(touched: bool) -> f64 {
    if touched { 1.0 } else { 0.0 }
}
