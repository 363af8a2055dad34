use crate::model::MAX_TASKS;
use bevy_ecs::component::Component;

/// The replication's progress and competence record (docs/model.md §5).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct Competence {
    /// Training trials done.
    pub trials_done: u64,
    /// Training trials the run has.
    pub trials_target: u64,
    /// Training moves done.
    pub moves_done: u64,
    /// An evaluation is due before the next trial.
    pub eval_due: bool,
    /// Stop the run at the first evaluation that meets the criterion.
    pub stop_at_criterion: bool,
    /// Evaluations done.
    pub evaluations: u32,
    /// Performance per task at the latest evaluation.
    pub performance: [f64; MAX_TASKS],
    /// Training trials done at the first evaluation meeting the criterion.
    pub trials_to_criterion: Option<u64>,
    /// 1-based index of the first training trial that touched each task.
    pub first_touch: [Option<u64>; MAX_TASKS],
    /// Trials per task since the latest evaluation.
    pub window_trials: [u32; MAX_TASKS],
    /// Sum of the trials' predictions p per task since the latest evaluation.
    pub window_prediction: [f64; MAX_TASKS],
    /// Running digest of every evaluation record.
    pub record_digest: u64,
    /// The 1-based trial at whose end a learned quantity was non-finite, and
    /// which; the run stopped there.
    pub fault: Option<(u64, crate::components::Fault)>,
}

impl Competence {
    /// A fresh record for a run of `trials_target` trials; the trial-0
    /// evaluation is due.
    pub fn new(trials_target: u64, stop_at_criterion: bool) -> Self {
        Self {
            trials_done: 0,
            trials_target,
            moves_done: 0,
            eval_due: true,
            stop_at_criterion,
            evaluations: 0,
            performance: [0.0; MAX_TASKS],
            trials_to_criterion: None,
            first_touch: [None; MAX_TASKS],
            window_trials: [0; MAX_TASKS],
            window_prediction: [0.0; MAX_TASKS],
            record_digest: crate::digest::Digest::default().value(),
            fault: None,
        }
    }
}
