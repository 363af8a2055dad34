use crate::model::MAX_TASKS;
use bevy_ecs::component::Component;

/// How the task of each trial is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SelectionRule {
    /// Softmax over K with temperature τ (docs/model.md §3).
    Softmax,
    /// Uniform over the tasks, K unused (the `random` condition).
    Uniform,
    /// Always this task, no draw (a lone expert, for calibration).
    Fixed(u8),
}

/// The selector (docs/model.md §3): one unit K per task, all zero at the start.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Selector {
    /// The units K.
    pub k: [f64; MAX_TASKS],
    /// The choice rule.
    pub rule: SelectionRule,
}
