//! What a replication reports while it runs: one record per evaluation
//! (docs/model.md §5) and, when asked, one per training trial. Systems push them into
//! the entity's [`Outbox`](crate::components::Outbox); the application drains
//! them in replication order.

use crate::model::MAX_TASKS;

/// One competence evaluation (docs/model.md §5). Arrays hold `n_tasks` valid entries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalRecord {
    /// Training trials done when it was taken.
    pub trial: u64,
    /// Training moves done when it was taken (the log's clock).
    pub moves: u64,
    /// Number of valid entries in the arrays.
    pub n_tasks: u8,
    /// Performance per task: touches / evaluation trials.
    pub performance: [f64; MAX_TASKS],
    /// Selection probability per task.
    pub probability: [f64; MAX_TASKS],
    /// Selector units K.
    pub k: [f64; MAX_TASKS],
    /// Share of the trials since the previous evaluation given to each task.
    pub share: [f64; MAX_TASKS],
    /// Predictor state per task: TP's u, else the mean prediction p of the
    /// task's trials since the previous evaluation (0 when it had none).
    pub predictor: [f64; MAX_TASKS],
}

/// One training trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialRecord {
    /// 1-based index of the trial.
    pub trial: u64,
    /// Training moves done at its end (the log's clock).
    pub moves_total: u64,
    /// Selected task.
    pub task: u8,
    /// Whether it ended in a successful touch.
    pub touched: bool,
    /// Moves it took.
    pub moves: u32,
    /// The prediction p used in R_s (docs/model.md §3).
    pub prediction: f64,
    /// The selector's intrinsic reinforcement R_s.
    pub reinforcement: f64,
}

/// The arm after one move of a sampled training trial (or at its start), for
/// replaying a trial step by step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoveRecord {
    /// 1-based index of the trial.
    pub trial: u64,
    /// Training moves done so far, this one included (the log's clock).
    pub moves_total: u64,
    /// Moves made in this trial so far (0: the start posture).
    pub move_in_trial: u32,
    /// Selected task.
    pub task: u8,
    /// (α, β) in degrees.
    pub angles: [f64; 2],
    /// Elbow position.
    pub elbow: [f64; 2],
    /// Hand position.
    pub hand: [f64; 2],
}

/// Any record, as the outbox holds them.
// Unboxed on purpose: the outbox reuses its capacity, so records cost no
// allocation; the evaluation variant is large but rare.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Record {
    /// A competence evaluation.
    Eval(EvalRecord),
    /// A training trial.
    Trial(TrialRecord),
    /// A move of a sampled trial.
    Move(MoveRecord),
}
