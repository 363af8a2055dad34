//! One component type per predictor kind (docs/model.md §4). Each keeps one weight set
//! per task and its own learning rate η_p, so replications of different cells
//! can share a world.

use crate::model::MAX_TASKS;
use crate::model::improvement::ErrorWindow;
use crate::model::rbf::NF;
use bevy_ecs::component::Component;

/// Inputs of the state-action predictors: [φ(s); ψ(Δ)].
pub const NXI: usize = 2 * NF;

/// Task Predictor (`tp`): one expected success u per task.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct TpPredictor {
    /// η_p.
    pub lr: f64,
    /// u per task.
    pub u: [f64; MAX_TASKS],
}

/// State Predictor (`sp`): y = u_e·φ(s).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct SpPredictor {
    /// η_p.
    pub lr: f64,
    /// Weights per task.
    pub w: [[f64; NF]; MAX_TASKS],
}

/// State-Action Predictor (`sap`): y = u_e·[φ(s); ψ(Δ)].
#[derive(Component, Clone, Debug, PartialEq)]
pub struct SapPredictor {
    /// η_p.
    pub lr: f64,
    /// Weights per task.
    pub w: [[f64; NXI]; MAX_TASKS],
}

/// State Predictor trained by TD (`sp-td`).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct SpTdPredictor {
    /// η_p.
    pub lr: f64,
    /// Weights per task.
    pub w: [[f64; NF]; MAX_TASKS],
    /// y(s) of the current state, computed when it was reached.
    pub y: f64,
}

/// State-Action Predictor trained SARSA-style (`sap-td`).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct SapTdPredictor {
    /// η_p.
    pub lr: f64,
    /// Weights per task.
    pub w: [[f64; NXI]; MAX_TASKS],
    /// Input of the previous move, whose update waits for the next move's y.
    pub pending: [f64; NXI],
    /// y of the previous move.
    pub pending_y: f64,
    /// Whether a previous move is waiting.
    pub has_pending: bool,
}

/// Task Predictor with prediction improvement (`tp-pi`): TP's u per task, and
/// per task the window of its recent absolute errors.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct TpPiPredictor {
    /// η_p.
    pub lr: f64,
    /// u per task.
    pub u: [f64; MAX_TASKS],
    /// Recent |touched − u| per task.
    pub windows: [ErrorWindow; MAX_TASKS],
}
