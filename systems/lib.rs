//! The ECS model of imsim: the components of one replication, the model
//! kernels of docs/model.md §1–§5, and the systems that advance every replication of a
//! world: by one arm move per run of the reference schedule, by a burst
//! of moves per run of the lockstep one.
//!
//! A replication is one entity. Its arm, its eight actor-critic experts, its
//! selector, its predictor (one component type per condition), its two random
//! streams, its trial state and its competence record are components
//! ([`components`]). The systems, one file each, run in the order that
//! [`build_reference_schedule`] declares once: evaluate, select, act, sense,
//! reward, TD update, predict, trial end; in the lockstep form
//! ([`build_burst_schedule`], [`lockstep`], [`simd`]) the middle five run as
//! one fused pass over packets of 8 replications, each packet making a burst
//! of moves in a row. Every system touches only the
//! components of its own entity, so a replication's bits depend on nothing but
//! its seed and the parameters (docs/model.md §7).
//!
//! A replication in a world of its own, stepped by the reference schedule
//! (one move of every unfinished replication per run) and read back as its
//! digest (the `digest` column of `replications.csv`):
//!
//! ```
//! use bevy_ecs::world::World;
//! use imsim_systems::components::{Exchange, Model, Outbox};
//! use imsim_systems::records::Record;
//! use imsim_systems::spawn::{cell_init, spawn_replication};
//! use imsim_systems::state_digest::replication_digest;
//! use imsim_systems::{Condition, Params, build_reference_schedule};
//!
//! let digest_after = |moves: usize| {
//!     let mut world = World::new();
//!     world.insert_resource(Model::new(&Params::default()));
//!     world.insert_resource(Exchange::default());
//!     // Replication 0 of the cell (tp, η_p = 0.05) of master seed 1, 100 trials.
//!     let init = cell_init(Condition::Tp, 0.05, 0, 100, 1);
//!     let entity = spawn_replication(&mut world, &init);
//!     let mut schedule = build_reference_schedule();
//!     for _ in 0..moves {
//!         schedule.run(&mut world);
//!     }
//!     // The trial-0 evaluation came first, into the replication's outbox.
//!     let outbox = world.get::<Outbox>(entity).unwrap();
//!     assert!(matches!(outbox.0.first(), Some(Record::Eval(e)) if e.trial == 0));
//!     replication_digest(world.entity(entity))
//! };
//! // The same seed gives the same bits; moving changes them.
//! assert_eq!(digest_after(500), digest_after(500));
//! assert_ne!(digest_after(500), digest_after(501));
//! ```
#![deny(missing_docs)]
// `unsafe` lives in `simd` alone (its module documentation argues why it
// is sound); everywhere else it is an error.
#![deny(unsafe_code)]
// bevy systems take wide query tuples by design.
#![allow(clippy::type_complexity)]

pub mod components;
pub mod condition;
pub mod digest;
pub mod lockstep;
pub mod model;
pub mod params;
pub mod records;
#[allow(unsafe_code)]
pub mod simd;
pub mod snapshot;
pub mod spawn;
pub mod state;
pub mod state_digest;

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

/// The label of both schedules: one run advances every unfinished
/// replication of a chunk, by a move in the reference form
/// ([`build_reference_schedule`]), by a burst in the lockstep form
/// ([`build_burst_schedule`]).
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct Advance;

/// The phases of one move, in the order they run.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum MovePhase {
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
    /// as one system each in the reference form. The lockstep form's
    /// one system ([`build_burst_schedule`]) is in this set and runs every
    /// phase of each move itself, in this enum's order.
    Move,
    /// Selector update, Task Predictor update and trial bookkeeping.
    TrialEnd,
}

/// A schedule on the single-threaded executor with ambiguity detection set
/// to error and the phases chained in the order of [`MovePhase`].
fn phased_schedule() -> Schedule {
    let mut schedule = Schedule::new(Advance);
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..Default::default()
    });
    schedule.configure_sets(
        (MovePhase::Evaluate, MovePhase::Select, MovePhase::Move, MovePhase::TrialEnd).chain(),
    );
    schedule
}

/// Builds the schedule of the lockstep form (issue 16): one run makes a
/// burst of moves of every replication of the chunk's world, which must hold
/// the [`lockstep::Packets`] of the burst (run it with
/// [`lockstep::run_burst`]; without them nothing moves). Its one system walks the
/// packets and, for each, every move of the burst through the phases of
/// [`MovePhase`] in their order (evaluate, select, the fused move, trial
/// end), so a replication goes through exactly the operations of as many
/// runs of [`build_reference_schedule`]. A world is small and
/// cache-resident; parallelism is across worlds, in the application.
pub fn build_burst_schedule() -> Schedule {
    let mut schedule = phased_schedule();
    schedule.add_systems(lockstep::burst.in_set(MovePhase::Move));
    schedule
}

/// Builds the schedule of one move in the reference form: every
/// system walks every replication, one after the other (evaluate, select,
/// act, sense, reward, TD update, predict, trial end). It is the executable
/// reference of the lockstep form, which must give the same bits; the
/// components are its whole state.
pub fn build_reference_schedule() -> Schedule {
    let mut schedule = phased_schedule();
    schedule.add_systems((
        evaluate::evaluate.in_set(MovePhase::Evaluate),
        select::select.in_set(MovePhase::Select),
        (act::act, sense::sense, reward::reward, td_update::td_update, predict::systems())
            .chain()
            .in_set(MovePhase::Move),
        trial_end::trial_end.in_set(MovePhase::TrialEnd),
    ));
    schedule
}
