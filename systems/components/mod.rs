//! The components of a replication entity, and the world's shared resources.
//! Components are data only; the systems are the verbs.

mod arm;
mod competence;
mod experts;
mod identity;
mod outbox;
mod predictors;
mod resources;
mod selector;
mod streams;
mod trial;

pub use arm::Arm;
pub use competence::Competence;
pub use experts::Experts;
pub use identity::ReplicaId;
pub use outbox::Outbox;
pub use predictors::{
    NXI, SapPredictor, SapTdPredictor, SpPredictor, SpTdPredictor, TpPiPredictor, TpPredictor,
};
pub use resources::{Exchange, Model, StartState};
pub use selector::{SelectionRule, Selector};
pub use streams::Streams;
pub use trial::{Fault, TrialPhase, TrialState, TrialTrace};
