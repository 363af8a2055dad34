//! The ECS model of imsim: the components of one replication, the model
//! kernels of docs/model.md §1–§5, and the systems that advance every replication of a
//! world by exactly one arm move per schedule run.
//!
//! A replication is one entity. Its arm, its eight actor-critic experts, its
//! selector, its predictor (one component type per condition), its two random
//! streams, its trial state and its competence record are components
//! ([`components`]). The systems, one file each, run in the order that
//! [`build_step_schedule`] declares once: evaluate, select, act, sense,
//! reward, TD update, predict, trial end; the middle five run as one fused
//! pass over packets of 8 replications in lockstep ([`lockstep`], [`simd`]). Every system touches only the
//! components of its own entity, so a replication's bits depend on nothing but
//! its seed and the parameters (docs/model.md §7).
#![deny(missing_docs)]
// bevy systems take wide query tuples by design.
#![allow(clippy::type_complexity)]

pub mod components;
pub mod condition;
pub mod digest;
pub mod lockstep;
pub mod model;
pub mod params;
pub mod records;
pub mod simd;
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
    /// Task choice and start posture for replications between trials (and,
    /// in the lockstep form, the copy of a starting trial into its lane).
    Select,
    /// The move itself: the selected expert's actor, the exploration noise,
    /// the move and the joint clamp (act); forward kinematics and φ(s′)
    /// (sense); the touch test and the ρ draw (reward); the TD update of the
    /// selected expert (TD update); the condition's per-move predictor step
    /// (predict) — in this order, as one fused lockstep pass per packet or
    /// as one system each in the per-replication form.
    Move,
    /// Selector update, Task Predictor update and trial bookkeeping.
    TrialEnd,
}

/// A schedule on the single-threaded executor with ambiguity detection set
/// to error and the phases chained in the order of [`StepPhase`].
fn phased_schedule() -> Schedule {
    let mut schedule = Schedule::new(Step);
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..Default::default()
    });
    schedule.configure_sets(
        (StepPhase::Evaluate, StepPhase::Select, StepPhase::Move, StepPhase::TrialEnd).chain(),
    );
    schedule
}

/// Builds the schedule of one move in the lockstep form (issue 16): evaluate,
/// select, then the copy of starting trials into their lanes, the fused
/// move of every packet ([`lockstep`]), and trial end for the trials that
/// ended. The chunk's world must hold the [`lockstep::Packets`] of a burst
/// ([`lockstep::begin`] … [`lockstep::end`]); without them nothing moves.
/// A world is small and cache-resident; parallelism is across worlds, in
/// the application.
pub fn build_step_schedule() -> Schedule {
    let mut schedule = phased_schedule();
    schedule.add_systems((
        evaluate::evaluate.in_set(StepPhase::Evaluate),
        (select::select, lockstep::load).chain().in_set(StepPhase::Select),
        lockstep::step.in_set(StepPhase::Move),
        trial_end::close_trials.in_set(StepPhase::TrialEnd),
    ));
    schedule
}

/// Builds the schedule of one move in the per-replication form: every
/// system walks every replication, one after the other (evaluate, select,
/// act, sense, reward, TD update, predict, trial end). It is the executable
/// reference of the lockstep form, which must give the same bits; the
/// components are its whole state.
pub fn build_reference_schedule() -> Schedule {
    let mut schedule = phased_schedule();
    schedule.add_systems((
        evaluate::evaluate.in_set(StepPhase::Evaluate),
        select::select.in_set(StepPhase::Select),
        (act::act, sense::sense, reward::reward, td_update::td_update, predict::systems())
            .chain()
            .in_set(StepPhase::Move),
        trial_end::trial_end.in_set(StepPhase::TrialEnd),
    ));
    schedule
}
