use crate::components::NXI;
use crate::model::expert::Action;
use crate::model::rbf::NF;
use bevy_ecs::component::Component;

/// Where a replication is in its run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrialPhase {
    /// Between trials: the next move starts a trial (select).
    Between,
    /// Inside a trial.
    Moving,
    /// The run is over (its last evaluation is done).
    Finished,
}

/// The current trial of a replication: what was selected, how far it is, and
/// the values carried from one move to the next (docs/model.md §2: each value is
/// computed once, when its state is reached).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct TrialState {
    /// Phase of the run.
    pub phase: TrialPhase,
    /// Selected task.
    pub task: u8,
    /// Moves made in this trial.
    pub moves: u32,
    /// RBF features φ(s) of the state before the move.
    pub phi: [f64; NF],
    /// RBF features φ(s') of the state after the move.
    pub phi_next: [f64; NF],
    /// V(s), computed when s was reached.
    pub value: f64,
    /// The move's actor outputs.
    pub action: Action,
    /// The move Δ in degrees, as commanded (before the joint clamp).
    pub delta: [f64; 2],
    /// The hand is in the selected object after the move (the trial ends).
    pub contact: bool,
    /// The contact is a success (R = 1): always with ρ = 1, else with probability ρ.
    pub touched: bool,
    /// The trial ends with this move (contact or time-out).
    pub ended: bool,
    /// The predictor's latest prediction y (docs/model.md §4: p of the touching move;
    /// of the first move with `predictor.signal = "first"`).
    pub prediction: f64,
    /// `predictor.signal = "mean-error"`: Σ |target − y| over the trial's moves so far.
    pub error: f64,
    /// A quantity found non-finite at the end of this trial.
    pub fault: Option<Fault>,
}

/// `predictor.target = "trial"` (`sp`, `sap`; docs/model.md §4): the inputs
/// of the trial's moves so far, summed (`sp` uses the first NF). A component
/// of its own, spawned only for the replications that read it, so the
/// others do not carry its 1.6 KB.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct TrialTrace(pub [f64; NXI]);

impl Default for TrialTrace {
    fn default() -> Self {
        Self([0.0; NXI])
    }
}

/// A learned quantity that became non-finite (NaN or ±∞), which stops the
/// replication; the task names whose weights or unit it was.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// A weight of this task's expert.
    Expert(u8),
    /// This task's selector unit K.
    Selector(u8),
    /// A weight (or u) of the predictor for this task.
    Predictor(u8),
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fault::Expert(t) => write!(f, "a weight of expert {t}"),
            Fault::Selector(t) => write!(f, "selector unit K_{t}"),
            Fault::Predictor(t) => write!(f, "a predictor weight of task {t}"),
        }
    }
}

impl Default for TrialState {
    fn default() -> Self {
        Self {
            phase: TrialPhase::Between,
            task: 0,
            moves: 0,
            phi: [0.0; NF],
            phi_next: [0.0; NF],
            value: 0.0,
            action: Action::default(),
            delta: [0.0; 2],
            contact: false,
            touched: false,
            ended: false,
            prediction: 0.0,
            error: 0.0,
            fault: None,
        }
    }
}
