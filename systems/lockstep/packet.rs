//! A packet: [`L`] replications of one predictor kind in structure-of-arrays
//! form, everything a move reads or writes, and the copies between a lane and
//! its replication's components (at a trial's start, at its end, and at the
//! edges of a burst).

use crate::components::{
    Arm, Competence, Exchange, Experts, Fault, Model, NXI, Outbox, SapPredictor, SapTdPredictor, Selector,
    SpPredictor, SpTdPredictor, Streams, TpPiPredictor, TpPredictor, TrialState, TrialTrace,
};
use crate::model::rbf::{GRID, NF};
use crate::simd::{F8, L};
use bevy_ecs::entity::Entity;
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;

/// Which predictor a packet's replications have (one kind per packet).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum MovePredictor {
    /// No per-move predictor (`tp`, `tp-pi`, `random`, lone experts).
    None,
    /// `sp`.
    Sp,
    /// `sp-td`.
    SpTd,
    /// `sap`.
    Sap,
    /// `sap-td`.
    SapTd,
}

/// The per-move state of up to [`L`] replications, lane `i` holding one
/// replication's values of every field.
pub struct Packet {
    /// The predictor kind of every lane.
    pub kind: MovePredictor,
    /// The replication of each lane (`Entity::PLACEHOLDER` for padding).
    pub entity: [Entity; L],
    /// Lanes inside a trial: their state here is the current one.
    pub active: u8,
    /// Moves each lane's replication has still to make in this burst (its
    /// own count: a frozen trial's moves are made without the lanes,
    /// `frozen.rs`).
    pub left: [u64; L],
    /// Lanes whose trial's moves are recorded.
    pub record: u8,
    /// Selected task.
    pub task: [usize; L],
    /// Moves made in the trial.
    pub moves: [u32; L],
    /// Training moves of the run.
    pub moves_done: [u64; L],
    /// The trial's 1-based index.
    pub trial: [u64; L],
    /// The training streams.
    pub rng: [Xoshiro256PlusPlus; L],
    /// Joint angles (degrees).
    pub angles: [F8; 2],
    /// Elbow position.
    pub elbow: [F8; 2],
    /// Hand position.
    pub hand: [F8; 2],
    /// Centre of the selected object.
    pub centre: [F8; 2],
    /// Radius of the selected object.
    pub radius: F8,
    /// The Gaussians of the first joint angle whose outer product with `gy`
    /// is φ (φ[i·GRID + j] = gx[i] · gy[j], the one multiplication of
    /// `Rbf2::features_into`, so φ itself is never stored), for s and s′:
    /// `gx[cur]` is the current state's.
    pub gx: [[F8; GRID]; 2],
    /// The Gaussians of the second joint angle, as `gx`.
    pub gy: [[F8; GRID]; 2],
    /// The factors of the learning walk's h, when some lanes' are those of
    /// the fixed start (`gx`, `gy` of φ(s′) in the others; scratch of a move).
    pub next: [[F8; GRID]; 2],
    /// Which buffer of `gx` and `gy` holds the factors of φ(s).
    pub cur: usize,
    /// V(s).
    pub value: F8,
    /// Noise-free actor outputs.
    pub out: [F8; 2],
    /// Executed actor outputs.
    pub noisy: [F8; 2],
    /// The move Δ (degrees).
    pub delta: [F8; 2],
    /// Lanes in contact with the selected object after the move.
    pub contact: u8,
    /// Lanes whose contact succeeded.
    pub touched: u8,
    /// Lanes whose trial ended with the move.
    pub ended: u8,
    /// The predictor's latest y.
    pub prediction: F8,
    /// Lanes between trials whose expert and predictor row of `task` are
    /// still the working copies here, newer than their components (kept for
    /// the next trial, which most often selects the same task; written back
    /// when it does not, before an evaluation, when the run ends and at the
    /// burst's end).
    pub resident: u8,
    /// Lanes whose `dots` (and `next_y`, for a kind whose learning walk
    /// makes it) are those of their current φ(s) and working weights: made
    /// by the previous move's learning walk (`grid::learn`), so the move
    /// need not make them again.
    pub ready: u8,
    /// Lanes whose trial ended with a fixed start to come: their `dots`,
    /// `next_y` and `start_value` are those of φ(s₀) of the start posture
    /// and their working weights (ready again at the next trial's copy in,
    /// if it keeps the resident expert).
    pub start_ready: u8,
    /// The actor's dots `lanes::dot(actor_j, φ(s))` of the next move.
    pub dots: [F8; 2],
    /// `sp` and `sp-td`: the predictor's y = `lanes::dot(w, φ(s))` of the next move.
    pub next_y: F8,
    /// V(s₀) = `lanes::dot(critic, φ(s₀))` of the start posture, in the
    /// lanes of `start_ready`.
    pub start_value: F8,
    /// The selected expert's critic weights (a working copy for the trial).
    pub critic: [F8; NF],
    /// The selected expert's actor weights.
    pub actor: [[F8; NF]; 2],
    /// The selected expert's actor biases.
    pub bias: [F8; 2],
    /// η_p.
    pub lr: F8,
    /// The selected task's predictor weights (the first NF for `sp`, `sp-td`;
    /// resident with the expert).
    pub w: [F8; NXI],
    /// A sum over the working expert's weights as the latest move stored
    /// them (each weight times a finite h ≥ 0, or itself: `grid::learn`), in
    /// no particular order: a witness of their finiteness (a sum with a NaN
    /// or an infinity in it is not finite, and once not finite no finite
    /// term brings it back, so a finite sum proves every weight finite; only
    /// an overflow of finite weights makes a false alarm, which the exact
    /// pass settles, `kernel::expert_finite`).
    pub expert_sum: F8,
    /// The same witness of the predictor row, written by the latest move
    /// that wrote the row (every move of a lane whose trial ends with it).
    pub row_sum: F8,
    /// `sap-td`: the input of the previous move.
    pub pending: [F8; NXI],
    /// `sap-td`: y of the previous move.
    pub pending_y: F8,
    /// `sap-td`: lanes with a previous move waiting.
    pub has_pending: u8,
    /// `sap-td`: lanes that wrote `pending` since their copy in (the others
    /// leave the component's as it is; a lane without a pending input never
    /// reads it, so it is copied in only when there is one).
    pub pending_written: u8,
    /// `sp-td`: y(s) of the current state.
    pub y: F8,
    /// `predictor.signal = "mean-error"`: the trial's error sum so far.
    pub error: F8,
    /// `predictor.target = "trial"`: the trial's inputs summed so far (the
    /// first NF for `sp`); copied in and out only for a replication with a
    /// [`TrialTrace`].
    pub trace: [F8; NXI],
}

impl Packet {
    /// An empty packet of `kind` (every lane padding).
    pub fn new(kind: MovePredictor) -> Box<Self> {
        let zero = F8::default();
        Box::new(Self {
            kind,
            entity: [Entity::PLACEHOLDER; L],
            active: 0,
            left: [0; L],
            record: 0,
            task: [0; L],
            moves: [0; L],
            moves_done: [0; L],
            trial: [0; L],
            rng: core::array::from_fn(|_| Xoshiro256PlusPlus::seed_from_u64(0)),
            angles: [zero; 2],
            elbow: [zero; 2],
            hand: [zero; 2],
            centre: [zero; 2],
            radius: zero,
            gx: [[zero; GRID]; 2],
            gy: [[zero; GRID]; 2],
            next: [[zero; GRID]; 2],
            cur: 0,
            value: zero,
            out: [zero; 2],
            noisy: [zero; 2],
            delta: [zero; 2],
            contact: 0,
            touched: 0,
            ended: 0,
            prediction: zero,
            resident: 0,
            ready: 0,
            start_ready: 0,
            dots: [zero; 2],
            next_y: zero,
            start_value: zero,
            critic: [zero; NF],
            actor: [[zero; NF]; 2],
            bias: [zero; 2],
            lr: zero,
            w: [zero; NXI],
            expert_sum: zero,
            row_sum: zero,
            pending: [zero; NXI],
            pending_y: zero,
            has_pending: 0,
            pending_written: 0,
            y: zero,
            error: zero,
            trace: [zero; NXI],
        })
    }

    /// Empties the packet for a new layout of `kind`.
    pub fn reset(&mut self, kind: MovePredictor) {
        self.kind = kind;
        self.entity = [Entity::PLACEHOLDER; L];
        self.active = 0;
        self.resident = 0;
        self.ready = 0;
        self.start_ready = 0;
        self.left = [0; L];
    }

    /// The lanes with moves left in the burst.
    pub fn moves_left(&self) -> u8 {
        (0..L).fold(0, |b, i| b | (u8::from(self.left[i] > 0) << i))
    }

    /// Puts replication `entity` in lane `i`, waiting to be loaded, with
    /// `moves` moves to make.
    pub fn assign(&mut self, i: usize, entity: Entity, moves: u64) {
        self.entity[i] = entity;
        self.left[i] = moves;
    }
}

/// The components of a replication a lane copies from and to (plain
/// references: nothing reads bevy's change ticks, which the lookup marks
/// once for every component it hands out).
pub struct Replica<'a> {
    /// The trial.
    pub trial: &'a mut TrialState,
    /// The arm.
    pub arm: &'a mut Arm,
    /// All experts.
    pub experts: &'a mut Experts,
    /// The random streams.
    pub streams: &'a mut Streams,
    /// The competence record.
    pub competence: &'a mut Competence,
    /// `sp`'s predictor.
    pub sp: Option<&'a mut SpPredictor>,
    /// `sap`'s predictor.
    pub sap: Option<&'a mut SapPredictor>,
    /// `sp-td`'s predictor.
    pub sp_td: Option<&'a mut SpTdPredictor>,
    /// `sap-td`'s predictor.
    pub sap_td: Option<&'a mut SapTdPredictor>,
    /// The outbox of records.
    pub outbox: &'a mut Outbox,
    /// The selector.
    pub selector: &'a mut Selector,
    /// `tp`'s Task Predictor.
    pub tp: Option<&'a mut TpPredictor>,
    /// `tp-pi`'s Task Predictor.
    pub pi: Option<&'a mut TpPiPredictor>,
    /// `sp`'s or `sap`'s trial trace (`predictor.target = "trial"`).
    pub trace: Option<&'a mut TrialTrace>,
}

/// Writes `x` into lane `i` of each element of `to`.
#[inline]
fn put(to: &mut [F8], i: usize, x: &[f64]) {
    for (t, &v) in to.iter_mut().zip(x) {
        t.0[i] = v;
    }
}

/// Reads lane `i` of each element of `from` into `x`.
#[inline]
fn get(from: &[F8], i: usize, x: &mut [f64]) {
    for (v, f) in x.iter_mut().zip(from) {
        *v = f.0[i];
    }
}

/// Bit `i` of `bits`.
#[inline]
pub fn bit(bits: u8, i: usize) -> bool {
    bits >> i & 1 == 1
}

impl Packet {
    /// Copies a replication inside a trial into lane `i` and activates it.
    pub fn load(&mut self, i: usize, r: &mut Replica<'_>, model: &Model, exchange: &Exchange) {
        let task = r.trial.task as usize;
        // A resident expert of the same task is the working copy already.
        let keep = bit(self.resident, i) && self.task[i] == task;
        if !keep {
            self.write_back(i, r);
        }
        self.resident &= !(1 << i);
        let t = &*r.trial;
        self.task[i] = task;
        self.moves[i] = t.moves;
        self.moves_done[i] = r.competence.moves_done;
        self.trial[i] = r.competence.trials_done + 1;
        let flag = 1u8 << i;
        self.record = (self.record & !flag) | if exchange.records_moves_of(self.trial[i]) { flag } else { 0 };
        self.rng[i] = r.streams.train.clone();
        for j in 0..2 {
            self.angles[j].0[i] = r.arm.angles[j];
            self.elbow[j].0[i] = r.arm.elbow[j];
            self.hand[j].0[i] = r.arm.hand[j];
            self.centre[j].0[i] = model.centres[task][j];
            self.out[j].0[i] = t.action.out[j];
            self.noisy[j].0[i] = t.action.noisy[j];
            self.delta[j].0[i] = t.delta[j];
        }
        self.radius.0[i] = model.radii[task];
        // φ(s) is the features of the arm's posture, whose factors the start
        // posture has precomputed.
        let angles = r.arm.angles;
        let at_start = angles.map(f64::to_bits) == model.start_deg.map(f64::to_bits);
        // The last move's walk made this φ(s₀)'s dots of the resident expert.
        let ready = keep && at_start && bit(self.start_ready, i);
        self.ready = (self.ready & !flag) | if ready { flag } else { 0 };
        self.start_ready &= !flag;
        let [gx, gy] = if at_start {
            model.start_state.factors
        } else {
            [model.state_rbf.first.eval(angles[0]), model.state_rbf.second.eval(angles[1])]
        };
        put(&mut self.gx[self.cur], i, &gx);
        put(&mut self.gy[self.cur], i, &gy);
        self.value.0[i] = t.value;
        self.prediction.0[i] = t.prediction;
        self.error.0[i] = t.error;
        if let Some(trace) = &r.trace {
            put(&mut self.trace, i, &trace.0);
        }
        if !keep {
            let e = &r.experts.0[task];
            put(&mut self.critic, i, &e.critic);
            put(&mut self.actor[0], i, &e.actor[0]);
            put(&mut self.actor[1], i, &e.actor[1]);
            put(&mut self.bias, i, &e.bias);
        }
        if let Some((lr, row)) = r.row(task) {
            self.lr.0[i] = lr;
            if !keep {
                put(&mut self.w, i, row);
            }
        }
        if let Some(p) = &r.sp_td {
            self.y.0[i] = p.y;
        }
        if let Some(p) = &r.sap_td {
            if p.has_pending {
                put(&mut self.pending, i, &p.pending);
                self.pending_y.0[i] = p.pending_y;
            }
            self.has_pending = (self.has_pending & !flag) | if p.has_pending { flag } else { 0 };
            self.pending_written &= !flag;
        }
        self.active |= flag;
    }

    /// Writes φ(s) = φ(s′) of lane `i` into its trial state, as `trial_end`
    /// leaves them after a move.
    pub fn store_phi(&self, i: usize, t: &mut TrialState) {
        let (gx, gy) = (&self.gx[self.cur], &self.gy[self.cur]);
        let (phi, phi_next) = (t.phi.as_chunks_mut::<GRID>().0, t.phi_next.as_chunks_mut::<GRID>().0);
        for ((row, row_next), x) in phi.iter_mut().zip(phi_next).zip(gx) {
            for ((o, o_next), y) in row.iter_mut().zip(row_next).zip(gy) {
                *o = x.0[i] * y.0[i];
                *o_next = *o;
            }
        }
    }

    /// Writes lane `i`'s working expert and predictor row back to their
    /// components if they are resident (newer than the components); no
    /// longer resident.
    pub fn write_back(&mut self, i: usize, r: &mut Replica<'_>) {
        if !bit(self.resident, i) {
            return;
        }
        let task = self.task[i];
        let e = &mut r.experts.0[task];
        get(&self.critic, i, &mut e.critic);
        get(&self.actor[0], i, &mut e.actor[0]);
        get(&self.actor[1], i, &mut e.actor[1]);
        get(&self.bias, i, &mut e.bias);
        if let Some(row) = r.row_mut(task) {
            get(&self.w, i, row);
        }
        self.resident &= !(1 << i);
    }

    /// Whether lane `i`'s predictor row (the first NF weights for `sp` and
    /// `sp-td`, NXI for `sap` and `sap-td`) is all finite after a move that
    /// ended its trial: its [`Packet::row_sum`] is finite, or else
    /// [`Packet::row_finite`] says so.
    pub fn row_finite_after_end(&self, i: usize) -> bool {
        self.row_sum.0[i].is_finite() || self.row_finite(i)
    }

    /// Whether lane `i`'s predictor row (the first NF weights for `sp` and
    /// `sp-td`, NXI for `sap` and `sap-td`) is all finite, as
    /// `lanes::all_finite` of the row; true without a per-move predictor. A
    /// scalar walk of the one lane.
    pub fn row_finite(&self, i: usize) -> bool {
        let len = match self.kind {
            MovePredictor::None => 0,
            MovePredictor::Sp | MovePredictor::SpTd => NF,
            MovePredictor::Sap | MovePredictor::SapTd => NXI,
        };
        self.w[..len].iter().all(|x| x.0[i].is_finite())
    }

    /// V(s) = `Expert::value(phi)` of lane `i`'s working expert: the same
    /// dot product over its critic weights.
    pub fn value_of(&self, i: usize, phi: &[f64; NF]) -> f64 {
        // Read in the lane where it lies: no copy of the critic first.
        crate::model::lanes::dot_by(|f| self.critic[f].0[i], phi)
    }

    /// Copies lane `i` back into its replication's components, as the
    /// per-replication systems would have left them after the same moves,
    /// except, when the burst goes `on` after this trial's end, φ(s) and
    /// φ(s′) (the next trial's start sets φ(s), its next copy back both, see
    /// [`Packet::store_phi`]) and the working expert and predictor row, which
    /// stay resident (see [`Packet::resident`]). At a trial's end, a
    /// predictor row that is not all finite ([`Packet::row_finite`]) is the
    /// trial's fault, as the predictor systems set it.
    pub fn store(&mut self, i: usize, r: &mut Replica<'_>, on: bool) {
        let task = self.task[i];
        if !on {
            self.store_phi(i, r.trial);
        }
        let t = &mut *r.trial;
        t.moves = self.moves[i];
        t.value = self.value.0[i];
        for j in 0..2 {
            t.action.out[j] = self.out[j].0[i];
            t.action.noisy[j] = self.noisy[j].0[i];
            t.delta[j] = self.delta[j].0[i];
            r.arm.angles[j] = self.angles[j].0[i];
            r.arm.elbow[j] = self.elbow[j].0[i];
            r.arm.hand[j] = self.hand[j].0[i];
        }
        t.contact = bit(self.contact, i);
        t.touched = bit(self.touched, i);
        t.ended = bit(self.ended, i);
        t.prediction = self.prediction.0[i];
        t.error = self.error.0[i];
        if let Some(trace) = &mut r.trace {
            get(&self.trace, i, &mut trace.0);
        }
        r.competence.moves_done = self.moves_done[i];
        r.streams.train = self.rng[i].clone();
        if t.ended && !self.row_finite_after_end(i) {
            t.fault = Some(Fault::Predictor(task as u8));
        }
        if let Some(p) = &mut r.sp_td {
            p.y = self.y.0[i];
        }
        if let Some(p) = &mut r.sap_td {
            if bit(self.pending_written, i) {
                get(&self.pending, i, &mut p.pending);
                p.pending_y = self.pending_y.0[i];
            }
            p.has_pending = bit(self.has_pending, i);
        }
        self.resident |= 1 << i;
        if !on {
            self.write_back(i, r);
        }
    }
}

impl Replica<'_> {
    /// η_p and the weight row of `task` of the replication's per-move
    /// predictor, if it has one (NF weights for `sp` and `sp-td`, NXI for
    /// `sap` and `sap-td`).
    pub(super) fn row(&self, task: usize) -> Option<(f64, &[f64])> {
        if let Some(p) = &self.sp {
            Some((p.lr, &p.w[task][..]))
        } else if let Some(p) = &self.sap {
            Some((p.lr, &p.w[task][..]))
        } else if let Some(p) = &self.sp_td {
            Some((p.lr, &p.w[task][..]))
        } else {
            self.sap_td.as_ref().map(|p| (p.lr, &p.w[task][..]))
        }
    }

    /// The weight row of [`Replica::row`], to write.
    fn row_mut(&mut self, task: usize) -> Option<&mut [f64]> {
        if let Some(p) = &mut self.sp {
            Some(&mut p.w[task][..])
        } else if let Some(p) = &mut self.sap {
            Some(&mut p.w[task][..])
        } else if let Some(p) = &mut self.sp_td {
            Some(&mut p.w[task][..])
        } else {
            self.sap_td.as_mut().map(|p| &mut p.w[task][..])
        }
    }
}
