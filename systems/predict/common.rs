//! What the predictor systems share: the state-action input, the 0/1
//! outcome they learn towards, and the readings of docs/model.md §4
//! (`predictor.signal`, `predictor.target`).

use crate::components::{Model, NXI, TrialState};
use crate::model::lanes::axpy;
use crate::model::rbf::NF;
use crate::params::PredictorSignal;

/// The state-action input [φ(s); ψ(Δ)] for features `phi` and move `step`.
#[inline]
pub(crate) fn state_action(model: &crate::components::Model, phi: &[f64; NF], step: [f64; 2]) -> [f64; NXI] {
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

/// `predictor.signal = "mean-error"`: the trial's error sum starts at 0 on
/// its first move.
#[inline]
pub(super) fn begin_error(model: &Model, trial: &mut TrialState) {
    if model.signal == PredictorSignal::MeanError && trial.moves == 0 {
        trial.error = 0.0;
    }
}

/// `predictor.signal = "mean-error"`: adds one update's |target − y|, `d`
/// being target − y.
#[inline]
pub(super) fn add_error(model: &Model, trial: &mut TrialState, d: f64) {
    if model.signal == PredictorSignal::MeanError {
        trial.error += d.abs();
    }
}

/// Makes `y` the trial's p: every move's (the last one stays), or only the
/// first move's with `predictor.signal = "first"`.
#[inline]
pub(super) fn report(model: &Model, trial: &mut TrialState, y: f64) {
    if model.signal != PredictorSignal::First || trial.moves == 0 {
        trial.prediction = y;
    }
}

/// `predictor.target = "trial"`, after the move's update towards 0: adds
/// the move's input `x` to the trial's `trace` (the first move starts it)
/// and, when the move ends the trial in a success, learns the whole trial
/// towards 1, w += η_p·trace, so every move's input has been learned with
/// η_p·(touched − y).
#[inline]
pub(super) fn trial_trace<const N: usize>(
    trace: &mut [f64; N],
    first: bool,
    touched: bool,
    w: &mut [f64; N],
    lr: f64,
    x: &[f64; N],
) {
    if first {
        *trace = *x;
    } else {
        trace.iter_mut().zip(x).for_each(|(t, x)| *t += x);
    }
    if touched {
        axpy(w, lr, trace);
    }
}
