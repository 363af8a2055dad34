//! The ECS model of imsim: the components of one replication, the model
//! kernels of docs/model.md §1–§5, and the systems that advance every replication of a
//! world by exactly one arm move per schedule run.
//!
//! A replication is one entity. Its arm, its eight actor-critic experts, its
//! selector, its predictor (one component type per condition), its two random
//! streams, its trial state and its competence record are components
//! ([`components`]). The systems, one file each, run in the order that
//! [`build_step_schedule`] declares once: evaluate, select, act, sense,
//! reward, TD update, predict, trial end. Every system touches only the
//! components of its own entity, so a replication's bits depend on nothing but
//! its seed and the parameters (docs/model.md §7).
#![deny(missing_docs)]
// bevy systems take wide query tuples by design.
#![allow(clippy::type_complexity)]

pub mod components;
pub mod condition;
pub mod digest;
pub mod model;
pub mod params;
pub mod records;
pub mod snapshot;
pub mod spawn;
pub mod state;

mod act;
mod evaluate;
mod predict;
mod reward;
mod select;
mod sense;
mod td_update;
mod trial_end;

pub use condition::Condition;
pub use params::{Params, ParamsError};

use bevy_ecs::schedule::{
    IntoScheduleConfigs, LogLevel, Schedule, ScheduleBuildSettings, ScheduleLabel, SingleThreadedExecutor,
    SystemSet,
};

/// The label of the schedule that advances every replication by one move.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct Step;

/// The phases of one move, in the order they run.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum StepPhase {
    /// Competence evaluations that are due (trial 0, every `eval_every` trials, the end).
    Evaluate,
    /// Task choice and start posture for replications between trials.
    Select,
    /// The selected expert's actor, exploration noise, the move and the joint clamp.
    Act,
    /// Forward kinematics and the RBF features of the new posture.
    Sense,
    /// The touch test of the selected object (and the ρ draw).
    Reward,
    /// The TD update of the selected expert's critic and actor.
    TdUpdate,
    /// The per-move step and update of the condition's predictor.
    Predict,
    /// Selector update, Task Predictor update and trial bookkeeping.
    TrialEnd,
}

/// Builds the schedule of one move: every system, in the one order of
/// [`StepPhase`], on the single-threaded executor (a world is small and
/// cache-resident; parallelism is across worlds, in the application), with
/// ambiguity detection set to error.
pub fn build_step_schedule() -> Schedule {
    let mut schedule = Schedule::new(Step);
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..Default::default()
    });
    schedule.configure_sets(
        (
            StepPhase::Evaluate,
            StepPhase::Select,
            StepPhase::Act,
            StepPhase::Sense,
            StepPhase::Reward,
            StepPhase::TdUpdate,
            StepPhase::Predict,
            StepPhase::TrialEnd,
        )
            .chain(),
    );
    schedule.add_systems((
        evaluate::evaluate.in_set(StepPhase::Evaluate),
        select::select.in_set(StepPhase::Select),
        act::act.in_set(StepPhase::Act),
        sense::sense.in_set(StepPhase::Sense),
        reward::reward.in_set(StepPhase::Reward),
        td_update::td_update.in_set(StepPhase::TdUpdate),
        predict::systems().in_set(StepPhase::Predict),
        trial_end::trial_end.in_set(StepPhase::TrialEnd),
    ));
    schedule
}
