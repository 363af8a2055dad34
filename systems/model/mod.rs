//! The model's pure kernels (docs/model.md §1–§3): kinematics, RBF features, the
//! actor-critic expert, the softmax selector, random draws and the fixed-order
//! vector arithmetic they share. No ECS here: every function is a plain
//! function of its arguments, unit-tested against hand-computed values.

pub mod expert;
pub mod improvement;
pub mod kinematics;
pub mod lanes;
pub mod random;
pub mod rbf;
pub mod reach;
pub mod softmax;

/// Number of tasks (and experts, and selector units) a replication holds at
/// most; the default layout uses all of them (docs/model.md §1).
pub const MAX_TASKS: usize = 8;
