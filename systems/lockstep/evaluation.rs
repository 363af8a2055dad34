//! Evaluations in lanes (issue 22): the evaluation trials of one
//! replication, each on its own stream, [`L`] side by side through the
//! evaluation's form of the move (act, sense, the touch test; no learning,
//! no predictor, no ρ draw). Every lane executes exactly the IEEE
//! operations of `evaluate::performance_of`, and a task's score is a count
//! of touches, so an evaluation has the same bits whichever lane a trial
//! takes and in whatever order the lanes finish.

use super::grid::{Grid, dot};
use super::kernel::{factors, logistic};
use super::packet::bit;
use crate::components::{Experts, Model, Selector};
use crate::evaluate::simulated;
use crate::model::MAX_TASKS;
use crate::model::kinematics::DEG;
use crate::model::random::{eval_stream, uniform_in};
use crate::model::rbf::{GRID, NF};
use crate::params::StartPosture;
use crate::simd::{F8, Isa, L, Lane, sincos};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use std::cell::RefCell;

/// Up to [`L`] evaluation trials of one replication, lane `i` holding one
/// trial's values of every field.
struct Trials {
    /// The actor weights of each lane's expert.
    actor: [[F8; NF]; 2],
    /// The actor biases of each lane's expert.
    bias: [F8; 2],
    /// Joint angles (degrees).
    angles: [F8; 2],
    /// The factors of φ(s) (see the packet's `gx`).
    gx: [F8; GRID],
    /// The factors of φ(s), second joint.
    gy: [F8; GRID],
    /// Centre of the lane's object.
    centre: [F8; 2],
    /// Radius of the lane's object.
    radius: F8,
    /// Each trial's evaluation stream.
    rng: [Xoshiro256PlusPlus; L],
    /// Moves made in the trial.
    moves: [u32; L],
    /// The task whose expert each lane holds ([`MAX_TASKS`]: none).
    task: [usize; L],
    /// Lanes inside a trial.
    active: u8,
}

thread_local! {
    /// One set of evaluation lanes per thread, reused by every evaluation.
    static TRIALS: RefCell<Box<Trials>> = RefCell::new(Box::new(Trials {
        actor: [[F8::default(); NF]; 2],
        bias: [F8::default(); 2],
        angles: [F8::default(); 2],
        gx: [F8::default(); GRID],
        gy: [F8::default(); GRID],
        centre: [F8::default(); 2],
        radius: F8::default(),
        rng: std::array::from_fn(|_| Xoshiro256PlusPlus::seed_from_u64(0)),
        moves: [0; L],
        task: [MAX_TASKS; L],
        active: 0,
    }));
}

/// What one evaluation reads: the model, the replication's evaluation key,
/// the evaluation's index and the experts.
struct Evaluation<'a> {
    model: &'a Model,
    key: u64,
    index: u32,
    experts: &'a Experts,
}

/// The performance of every task at evaluation `index` of the replication
/// of key `key`, as `evaluate::performances` computes it (the same bits),
/// the trials side by side in lanes on the instruction set `isa`.
pub(super) fn performances(
    isa: Isa,
    model: &Model,
    key: u64,
    index: u32,
    experts: &Experts,
    selector: &Selector,
) -> [f64; MAX_TASKS] {
    let mut queue = simulated(model, selector).flat_map(|t| (0..model.eval_trials).map(move |j| (t, j)));
    let mut touches = [0u32; MAX_TASKS];
    let e = Evaluation { model, key, index, experts };
    TRIALS.with(|t| run_on(isa, &mut t.borrow_mut(), &e, &mut queue, &mut touches));
    let mut performance = [0.0; MAX_TASKS];
    for t in simulated(model, selector) {
        performance[t] = f64::from(touches[t]) / f64::from(model.eval_trials);
    }
    performance
}

crate::simd::lanes_entry! {
    /// Every trial of `queue` (task, evaluation trial) through the lanes on
    /// the instruction set `isa`, counting each task's touches.
    fn run_on(
        t: &mut Trials,
        e: &Evaluation,
        queue: &mut dyn Iterator<Item = (usize, u32)>,
        touches: &mut [u32; MAX_TASKS],
    ) = run;
}

/// See [`run_on`]: a free lane takes the next trial of `queue` before every
/// move, until the queue is empty and every lane's trial has ended.
#[inline(always)]
fn run<V: Lane>(
    t: &mut Trials,
    e: &Evaluation,
    queue: &mut dyn Iterator<Item = (usize, u32)>,
    touches: &mut [u32; MAX_TASKS],
) {
    // The lanes hold no expert of this evaluation yet (the set is the thread's).
    t.task = [MAX_TASKS; L];
    t.active = 0;
    let mut more = true;
    loop {
        for i in 0..L {
            if more && !bit(t.active, i) {
                match queue.next() {
                    Some((task, trial)) => t.start(i, e, task, trial),
                    None => more = false,
                }
            }
        }
        if t.active == 0 {
            return;
        }
        let (contact, ended) = advance::<V>(t, e.model);
        for i in (0..L).filter(|&i| bit(contact, i)) {
            touches[t.task[i]] += 1;
        }
        t.active &= !ended;
    }
}

impl Trials {
    /// Starts evaluation trial `trial` of task `task` in lane `i`: its
    /// stream, its start posture (drawn from that stream when the rule is
    /// random) and, unless the lane holds it already, its expert.
    fn start(&mut self, i: usize, e: &Evaluation, task: usize, trial: u32) {
        let m = e.model;
        let rng = &mut self.rng[i];
        *rng = eval_stream(e.key, e.index, task, trial);
        let (angles, fx, fy) = match m.eval_start {
            StartPosture::Fixed => (m.start_deg, m.start_state.factors[0], m.start_state.factors[1]),
            StartPosture::Random => {
                let a = m.start_posture(StartPosture::Random, rng);
                (a, m.state_rbf.first.eval(a[0]), m.state_rbf.second.eval(a[1]))
            }
        };
        for k in 0..GRID {
            self.gx[k].0[i] = fx[k];
            self.gy[k].0[i] = fy[k];
        }
        for (j, angle) in angles.into_iter().enumerate() {
            self.angles[j].0[i] = angle;
            self.centre[j].0[i] = m.centres[task][j];
        }
        self.radius.0[i] = m.radii[task];
        if self.task[i] != task {
            let expert = &e.experts.0[task];
            for j in 0..2 {
                for (lane, w) in self.actor[j].iter_mut().zip(&expert.actor[j]) {
                    lane.0[i] = *w;
                }
                self.bias[j].0[i] = expert.bias[j];
            }
            self.task[i] = task;
        }
        self.moves[i] = 0;
        self.active |= 1 << i;
    }
}

/// One move of every active lane of `t`; returns the lanes in contact with
/// their object and the lanes whose trial ended (a contact or the time-out).
#[inline(always)]
fn advance<V: Lane>(t: &mut Trials, m: &Model) -> (u8, u8) {
    let active = t.active;
    let phi = Grid { x: &t.gx, y: &t.gy };
    let out = [
        logistic(V::load(&t.bias[0]) + dot::<V>(&t.actor[0], phi)),
        logistic(V::load(&t.bias[1]) + dot::<V>(&t.actor[1], phi)),
    ];
    let mut q = [F8::default(); 2];
    for i in (0..L).filter(|&i| bit(active, i)) {
        q[0].0[i] = uniform_in(&mut t.rng[i], -m.noise, m.noise);
        q[1].0[i] = uniform_in(&mut t.rng[i], -m.noise, m.noise);
    }
    let (zero, one, half, range) = (V::splat(0.0), V::splat(1.0), V::splat(0.5), V::splat(m.move_range));
    let (lo, hi) = (V::splat(m.geometry.joint_min), V::splat(m.geometry.joint_max));
    let mut a = [zero; 2];
    for j in 0..2 {
        let noisy = (out[j] + V::load(&q[j])).clamp(zero, one);
        a[j] = (V::load(&t.angles[j]) + (noisy - half) * range).clamp(lo, hi);
        a[j].store(&mut t.angles[j]);
    }

    let (sa, ca) = sincos(a[0] * V::splat(DEG));
    let (upper, fore) = (V::splat(m.geometry.upper), V::splat(m.geometry.fore));
    let (sg, cg) = sincos((a[0] + a[1] - V::splat(180.0)) * V::splat(DEG));
    let hand = [upper * ca + fore * cg, upper * sa + fore * sg];
    factors(&m.state_rbf, a[0], a[1], &mut t.gx, &mut t.gy);

    let dx = hand[0] - V::load(&t.centre[0]);
    let dy = hand[1] - V::load(&t.centre[1]);
    let r = V::load(&t.radius);
    let contact = V::bits((dx * dx + dy * dy).le(r * r)) & active;
    let mut ended = contact;
    for i in (0..L).filter(|&i| bit(active, i)) {
        t.moves[i] += 1;
        if t.moves[i] >= m.max_moves {
            ended |= 1 << i;
        }
    }
    (contact, ended)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::SelectionRule;
    use crate::evaluate;
    use crate::model::random::uniform_in;
    use crate::params::{EvalStart, Params};

    /// Experts with weights drawn from U[−w, w) (w = 0: all zero), the
    /// biases from U[−2, 2) (an arm that drifts, and so touches some objects).
    fn experts(seed: u64, w: f64) -> Experts {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut experts = Experts::default();
        for e in &mut experts.0 {
            for x in e.critic.iter_mut().chain(e.actor.as_flattened_mut()) {
                *x = uniform_in(&mut rng, -w, w);
            }
            for b in &mut e.bias {
                *b = uniform_in(&mut rng, -2.0, 2.0);
            }
        }
        experts
    }

    /// The lanes give the reference's bits under every instruction set this
    /// CPU has, for untrained and random experts, every start rule, lone
    /// experts and several trial counts (so lanes refill across tasks and
    /// the last packet is partly empty), two replications' experts taking
    /// turns on the thread's lanes.
    #[test]
    fn lanes_give_the_bits_of_the_reference() {
        let (mut checked, mut differ) = (0, 0);
        for (case, (eval_start, trials, width)) in [
            (EvalStart::Training, 20, 0.0),
            (EvalStart::Training, 20, 3.0),
            (EvalStart::Random, 7, 3.0),
            (EvalStart::Random, 1, 10.0),
            (EvalStart::Fixed, 33, 1.0),
        ]
        .into_iter()
        .enumerate()
        {
            let mut params = Params::default();
            params.evaluation.start = eval_start;
            params.evaluation.trials = trials;
            let model = Model::new(&params);
            let pair = [experts(case as u64, width), experts(100 + case as u64, 3.0)];
            for rule in [SelectionRule::Softmax, SelectionRule::Fixed(1)] {
                let selector = Selector { k: [0.0; MAX_TASKS], rule };
                for index in [0, 1, 399] {
                    let key = 0x5EED ^ case as u64;
                    let reference =
                        pair.each_ref().map(|e| evaluate::performances(&model, key, index, e, &selector));
                    differ += usize::from(reference[0] != reference[1]);
                    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
                        for (experts, want) in pair.iter().zip(&reference) {
                            let lanes = performances(isa, &model, key, index, experts, &selector);
                            assert_eq!(
                                lanes.map(f64::to_bits),
                                want.map(f64::to_bits),
                                "{isa:?} case {case}"
                            );
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked >= 60);
        assert!(differ >= 5, "the two sets of experts score differently ({differ} evaluations)");
    }
}
