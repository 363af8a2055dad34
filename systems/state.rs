//! One description of a replication's state: every field of every
//! component, in one fixed order, each marked with whether the replication
//! digest covers it. Saving a snapshot, restoring one and computing the
//! digest are three [`Visitor`]s over this one walk ([`describe`]), so a new
//! field is one edit here; [`describe`] destructures every component without
//! `..`, so a field that is not described does not compile.

use crate::components::{
    Arm, Competence, Experts, Fault, NXI, SapPredictor, SapTdPredictor, Selector, SpPredictor, SpTdPredictor,
    Streams, TpPiPredictor, TpPredictor, TrialPhase, TrialState, TrialTrace,
};
use crate::model::expert::{Action, Expert};
use crate::model::improvement::ErrorWindow;
use bevy_ecs::world::{EntityRef, EntityWorldMut};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Whether a field enters the replication digest. Every field is in a snapshot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cover {
    /// In the snapshot and the digest.
    Digest,
    /// In the snapshot only (bookkeeping the digest's fields already imply,
    /// or flags of the move in progress).
    Snapshot,
}

/// What walks the fields of a replication's state, in [`describe`]'s order.
/// A writer or a digest leaves the fields as they are; a reader overwrites
/// them (and records the first bad value, see [`Visitor::invalid`]).
pub trait Visitor {
    /// A byte.
    fn u8(&mut self, x: &mut u8, cover: Cover);
    /// A 32-bit integer.
    fn u32(&mut self, x: &mut u32, cover: Cover);
    /// A 64-bit integer.
    fn u64(&mut self, x: &mut u64, cover: Cover);
    /// A boolean.
    fn bool(&mut self, x: &mut bool, cover: Cover);
    /// Floats, by their bits.
    fn f64s(&mut self, xs: &mut [f64], cover: Cover);
    /// An optional integer (the digest mixes `None` as `u64::MAX`).
    fn opt_u64(&mut self, x: &mut Option<u64>, cover: Cover);
    /// Two small integers the digest mixes as one word, `lo | hi << shift`.
    fn packed(&mut self, lo: &mut u32, hi: &mut u32, shift: u32, cover: Cover);
    /// A random stream (the digest mixes its next draw, which pins its position).
    fn stream(&mut self, rng: &mut Xoshiro256PlusPlus, cover: Cover);
    /// A value the replication already has from its init (`what`): a
    /// writer stores it, a reader checks that the stored value is the same,
    /// the digest skips it.
    fn agree(&mut self, x: u64, what: Given);
    /// A reader met a value that is out of range for `what`.
    fn invalid(&mut self, what: &str);
}

/// What a replication has from its init that a snapshot must agree with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Given {
    /// The run length, in training trials.
    RunLength,
    /// The predictor kind, as [`Predictor::kind`].
    Predictor,
    /// The bits of the predictor learning rate η_p.
    LearningRate,
}

impl Given {
    /// `x` as a person reads it, e.g. "run length 1000" or "predictor sap".
    pub fn show(self, x: u64) -> String {
        match self {
            Given::RunLength => format!("run length {x}"),
            Given::Predictor => {
                let name = Predictor::NAMES.get(x as usize).copied().unwrap_or("unknown");
                format!("predictor {name}")
            }
            Given::LearningRate => format!("predictor learning rate {}", f64::from_bits(x)),
        }
    }
}

/// The predictor component of a replication (one at most; `random` has none).
// Held by value in one transient copy of a replication (for a snapshot or a
// digest), so the size of the largest predictor costs nothing per move.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Predictor {
    /// No predictor (`random`, lone experts).
    None,
    /// `tp`.
    Tp(TpPredictor),
    /// `tp-pi`.
    TpPi(TpPiPredictor),
    /// `sp`.
    Sp(SpPredictor),
    /// `sap`.
    Sap(SapPredictor),
    /// `sp-td`.
    SpTd(SpTdPredictor),
    /// `sap-td`.
    SapTd(SapTdPredictor),
}

impl Predictor {
    /// The names of the kinds, by [`Predictor::kind`].
    pub const NAMES: [&str; 7] = ["none", "tp", "tp-pi", "sp", "sap", "sp-td", "sap-td"];

    /// The kind's index into [`Predictor::NAMES`].
    pub fn kind(&self) -> u8 {
        match self {
            Predictor::None => 0,
            Predictor::Tp(_) => 1,
            Predictor::TpPi(_) => 2,
            Predictor::Sp(_) => 3,
            Predictor::Sap(_) => 4,
            Predictor::SpTd(_) => 5,
            Predictor::SapTd(_) => 6,
        }
    }
}

/// Every component of a replication that changes while it runs, by value
/// (its identity, selection rule and outbox come from its init and are not
/// state).
#[derive(Clone, Debug)]
pub struct ReplicationState {
    /// The arm.
    pub arm: Arm,
    /// The eight experts.
    pub experts: Experts,
    /// The selector.
    pub selector: Selector,
    /// The predictor.
    pub predictor: Predictor,
    /// The trial in progress.
    pub trial: TrialState,
    /// Its trace, if the replication has one ([`TrialTrace`]).
    pub trace: Option<TrialTrace>,
    /// The competence record.
    pub competence: Competence,
    /// Both random streams.
    pub streams: Streams,
}

impl ReplicationState {
    /// A copy of the state of a replication entity.
    pub fn of(entity: EntityRef<'_>) -> Self {
        let predictor = if let Some(p) = entity.get::<TpPredictor>() {
            Predictor::Tp(p.clone())
        } else if let Some(p) = entity.get::<TpPiPredictor>() {
            Predictor::TpPi(p.clone())
        } else if let Some(p) = entity.get::<SpPredictor>() {
            Predictor::Sp(p.clone())
        } else if let Some(p) = entity.get::<SapPredictor>() {
            Predictor::Sap(p.clone())
        } else if let Some(p) = entity.get::<SpTdPredictor>() {
            Predictor::SpTd(p.clone())
        } else if let Some(p) = entity.get::<SapTdPredictor>() {
            Predictor::SapTd(p.clone())
        } else {
            Predictor::None
        };
        Self {
            arm: *entity.get::<Arm>().expect("replications have an arm"),
            experts: entity.get::<Experts>().expect("replications have experts").clone(),
            selector: *entity.get::<Selector>().expect("replications have a selector"),
            predictor,
            trial: entity.get::<TrialState>().expect("replications have a trial state").clone(),
            trace: entity.get::<TrialTrace>().cloned(),
            competence: entity.get::<Competence>().expect("replications have a competence record").clone(),
            streams: entity.get::<Streams>().expect("replications have streams").clone(),
        }
    }

    /// Writes this state into the components of `entity` (a replication
    /// spawned from the same init, so it carries the same predictor kind and
    /// a [`TrialTrace`] exactly if this state has one).
    pub fn apply(self, entity: &mut EntityWorldMut<'_>) {
        if let Some(trace) = self.trace {
            entity.insert(trace);
        }
        match self.predictor {
            Predictor::None => {}
            Predictor::Tp(p) => {
                entity.insert(p);
            }
            Predictor::TpPi(p) => {
                entity.insert(p);
            }
            Predictor::Sp(p) => {
                entity.insert(p);
            }
            Predictor::Sap(p) => {
                entity.insert(p);
            }
            Predictor::SpTd(p) => {
                entity.insert(p);
            }
            Predictor::SapTd(p) => {
                entity.insert(p);
            }
        }
        entity.insert((self.arm, self.experts, self.selector, self.trial, self.competence, self.streams));
    }
}

/// Walks every field of `state` in the one fixed order of snapshots and
/// digests: arm, experts, selector, predictor, trial, competence, streams.
pub fn describe<V: Visitor>(state: &mut ReplicationState, v: &mut V) {
    use Cover::{Digest as D, Snapshot as S};
    let ReplicationState { arm, experts, selector, predictor, trial, trace, competence, streams } = state;

    let Arm { angles, elbow, hand } = arm;
    v.f64s(angles, D);
    v.f64s(elbow, D);
    v.f64s(hand, D);

    for expert in &mut experts.0 {
        let Expert { critic, actor, bias } = expert;
        v.f64s(critic, D);
        v.f64s(actor.as_flattened_mut(), D);
        v.f64s(bias, D);
    }

    // The rule comes from the init (the condition), not from the run.
    let Selector { k, rule: _ } = selector;
    v.f64s(k, D);

    describe_predictor(predictor, v);

    let TrialState {
        phase,
        task,
        moves,
        phi,
        phi_next,
        value,
        action: Action { out, noisy },
        delta,
        contact,
        touched,
        ended,
        prediction,
        error,
        fault,
    } = trial;
    let mut code = match phase {
        TrialPhase::Between => 0,
        TrialPhase::Moving => 1,
        TrialPhase::Finished => 2,
    };
    v.u8(&mut code, S);
    *phase = match code {
        0 => TrialPhase::Between,
        1 => TrialPhase::Moving,
        2 => TrialPhase::Finished,
        _ => {
            v.invalid("trial phase");
            TrialPhase::Finished
        }
    };
    let mut task32 = u32::from(*task);
    v.packed(&mut task32, moves, 8, D);
    *task = u8::try_from(task32).unwrap_or_else(|_| {
        v.invalid("selected task");
        0
    });
    v.f64s(phi, D);
    v.f64s(phi_next, D);
    v.f64s(std::slice::from_mut(value), D);
    v.f64s(out, D);
    v.f64s(noisy, D);
    v.f64s(delta, D);
    v.bool(contact, S);
    v.bool(touched, S);
    v.bool(ended, S);
    v.f64s(std::slice::from_mut(prediction), D);
    // The readings' per-trial sums (docs/model.md §4): 0 unless a reading
    // uses them, and consumed at the trial's end, where their effect is in
    // the weights and K the digest covers.
    v.f64s(std::slice::from_mut(error), S);
    // A replication without a trace stores zeros in its place (one snapshot
    // layout for every reading) and reads back nothing else.
    match trace {
        Some(trace) => v.f64s(&mut trace.0, S),
        None => {
            let mut zeros = [0.0; NXI];
            v.f64s(&mut zeros, S);
            if zeros.iter().any(|x| x.to_bits() != 0) {
                v.invalid("trial trace of a replication that has none");
            }
        }
    }
    describe_fault(fault, v);

    let Competence {
        trials_done,
        trials_target,
        moves_done,
        eval_due,
        stop_at_criterion,
        evaluations,
        performance,
        trials_to_criterion,
        first_touch,
        window_trials,
        window_prediction,
        record_digest,
        fault,
    } = competence;
    v.u64(trials_done, D);
    v.agree(*trials_target, Given::RunLength);
    v.u64(moves_done, D);
    v.bool(eval_due, S);
    v.bool(stop_at_criterion, S);
    v.u32(evaluations, S);
    v.f64s(performance, S);
    v.opt_u64(trials_to_criterion, D);
    first_touch.iter_mut().for_each(|t| v.opt_u64(t, S));
    window_trials.iter_mut().for_each(|n| v.u32(n, S));
    v.f64s(window_prediction, S);
    v.u64(record_digest, D);
    let mut at = fault.map(|(trial, _)| trial);
    let mut what = fault.map(|(_, f)| f);
    v.opt_u64(&mut at, S);
    describe_fault(&mut what, v);
    *fault = match (at, what) {
        (Some(t), Some(f)) => Some((t, f)),
        (None, None) => None,
        _ => {
            v.invalid("fault (a fault without its trial)");
            None
        }
    };

    let Streams { train, eval_key } = streams;
    v.stream(train, D);
    v.u64(eval_key, D);
}

fn describe_predictor<V: Visitor>(predictor: &mut Predictor, v: &mut V) {
    use Cover::Digest as D;
    v.agree(u64::from(predictor.kind()), Given::Predictor);
    let lr = |v: &mut V, lr: f64| v.agree(lr.to_bits(), Given::LearningRate);
    match predictor {
        Predictor::None => {}
        Predictor::Tp(TpPredictor { lr: rate, u }) => {
            lr(v, *rate);
            v.f64s(u, D);
        }
        Predictor::TpPi(TpPiPredictor { lr: rate, u, windows }) => {
            lr(v, *rate);
            v.f64s(u, D);
            windows.iter_mut().for_each(|w| describe_window(w, v));
        }
        Predictor::Sp(SpPredictor { lr: rate, w }) => {
            lr(v, *rate);
            v.f64s(w.as_flattened_mut(), D);
        }
        Predictor::Sap(SapPredictor { lr: rate, w }) => {
            lr(v, *rate);
            v.f64s(w.as_flattened_mut(), D);
        }
        Predictor::SpTd(SpTdPredictor { lr: rate, w, y }) => {
            lr(v, *rate);
            v.f64s(w.as_flattened_mut(), D);
            v.f64s(std::slice::from_mut(y), D);
        }
        Predictor::SapTd(SapTdPredictor { lr: rate, w, pending, pending_y, has_pending }) => {
            lr(v, *rate);
            v.f64s(w.as_flattened_mut(), D);
            v.f64s(pending, D);
            v.f64s(std::slice::from_mut(pending_y), D);
            v.bool(has_pending, D);
        }
    }
}

fn describe_window<V: Visitor>(w: &mut ErrorWindow, v: &mut V) {
    let (slots, head) = w.slots();
    let (mut slots, mut len, mut head) = (*slots, w.len() as u32, head as u32);
    v.f64s(&mut slots, Cover::Digest);
    v.packed(&mut len, &mut head, 32, Cover::Digest);
    match ErrorWindow::from_parts(slots, len as usize, head as usize) {
        Some(back) => *w = back,
        None => v.invalid("error window"),
    }
}

fn describe_fault<V: Visitor>(fault: &mut Option<Fault>, v: &mut V) {
    let (mut tag, mut task) = match *fault {
        None => (0, 0),
        Some(Fault::Expert(t)) => (1, t),
        Some(Fault::Selector(t)) => (2, t),
        Some(Fault::Predictor(t)) => (3, t),
    };
    v.u8(&mut tag, Cover::Snapshot);
    if tag != 0 {
        v.u8(&mut task, Cover::Snapshot);
    }
    *fault = match tag {
        0 => None,
        1 => Some(Fault::Expert(task)),
        2 => Some(Fault::Selector(task)),
        3 => Some(Fault::Predictor(task)),
        _ => {
            v.invalid("fault kind");
            None
        }
    };
}

#[cfg(test)]
mod tests;
