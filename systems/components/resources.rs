use crate::model::MAX_TASKS;
use crate::model::expert::{Action, Expert, Rates};
use crate::model::kinematics::Geometry;
use crate::model::random::uniform_in;
use crate::model::rbf::{GRID, NF, Rbf2};
use crate::params::{
    EvalStart, Params, PredictorSignal, PredictorState, PredictorTarget, StartPosture, TimeoutRule,
};
use bevy_ecs::resource::Resource;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64};

/// The model's constants, compiled from validated [`Params`] into the form the
/// systems use (degrees, precomputed RBFs, fixed-size object arrays).
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct Model {
    /// Arm geometry and joint range.
    pub geometry: Geometry,
    /// Start posture rule of training trials.
    pub start: StartPosture,
    /// Start posture rule of evaluation trials.
    pub eval_start: StartPosture,
    /// Half-width of the initial weights' uniform draw (0: all zero).
    pub init_half_width: f64,
    /// Whether V(s') = 0 at the time-out.
    pub timeout_terminal: bool,
    /// Fixed start posture (degrees).
    pub start_deg: [f64; 2],
    /// The fixed start posture's elbow, hand and RBF features φ(s₀),
    /// computed once (the same bits as computing them at every trial start).
    pub start_state: StartState,
    /// Moves before a time-out.
    pub max_moves: u32,
    /// Number of tasks in use.
    pub n_tasks: usize,
    /// Object centres.
    pub centres: [[f64; 2]; MAX_TASKS],
    /// Object radii.
    pub radii: [f64; MAX_TASKS],
    /// Whether each task counts for the criterion.
    pub learnable: [bool; MAX_TASKS],
    /// Whether no posture can touch each task's object
    /// ([`Geometry::out_of_reach`], [`Geometry::out_of_joint_reach`]): its evaluations score 0 without a move,
    /// and its training trials are frozen while its expert is zero (the
    /// lockstep form's `frozen.rs`).
    pub unreachable: [bool; MAX_TASKS],
    /// State RBF φ over (α, β).
    pub state_rbf: Rbf2,
    /// Move RBF ψ over (Δα, Δβ).
    pub move_rbf: Rbf2,
    /// Exploration half-width.
    pub noise: f64,
    /// Move range in degrees.
    pub move_range: f64,
    /// Expert learning constants.
    pub rates: Rates,
    /// Softmax temperature τ.
    pub tau: f64,
    /// Selector learning rate α.
    pub alpha: f64,
    /// γ_p of the TD predictors.
    pub predictor_gamma: f64,
    /// `sp` reads φ(s′) instead of φ(s) (`predictor.state = "reached"`).
    pub sp_reached: bool,
    /// `sp` and `sap` learn the trial's outcome on every move
    /// (`predictor.target = "trial"`).
    pub trial_target: bool,
    /// Which prediction of a trial makes R_s (`predictor.signal`).
    pub signal: PredictorSignal,
    /// W of `tp-pi`.
    pub pi_window: usize,
    /// Training trials between evaluations.
    pub eval_every: u64,
    /// Evaluation trials per task.
    pub eval_trials: u32,
    /// Criterion performance.
    pub criterion: f64,
    /// ρ.
    pub touch_probability: f64,
}

impl Model {
    /// Compiles validated parameters.
    pub fn new(p: &Params) -> Self {
        let n_tasks = p.objects.len().min(MAX_TASKS);
        let mut centres = [[0.0; 2]; MAX_TASKS];
        let mut radii = [0.0; MAX_TASKS];
        let mut learnable = [false; MAX_TASKS];
        for (i, o) in p.objects.iter().take(n_tasks).enumerate() {
            centres[i] = [o.x, o.y];
            radii[i] = o.r;
            learnable[i] = o.class.learnable();
        }
        let [lo, hi] = p.arm.joint_range_deg;
        let half = p.expert.move_range_deg / 2.0;
        let geometry =
            Geometry { upper: p.arm.upper_length, fore: p.arm.fore_length, joint_min: lo, joint_max: hi };
        let mut unreachable = [false; MAX_TASKS];
        for t in 0..n_tasks {
            unreachable[t] = geometry.out_of_reach(centres[t], radii[t])
                || geometry.out_of_joint_reach(centres[t], radii[t]);
        }
        let state_rbf = Rbf2::square(lo, hi, p.expert.rbf_sigma_deg);
        let (elbow, hand) = geometry.forward(p.arm.start_deg);
        let mut phi = [0.0; NF];
        state_rbf.features_into(p.arm.start_deg[0], p.arm.start_deg[1], &mut phi);
        let factors = [state_rbf.first.eval(p.arm.start_deg[0]), state_rbf.second.eval(p.arm.start_deg[1])];
        Self {
            geometry,
            start: p.arm.start,
            eval_start: match p.evaluation.start {
                EvalStart::Training => p.arm.start,
                EvalStart::Fixed => StartPosture::Fixed,
                EvalStart::Random => StartPosture::Random,
            },
            init_half_width: p.expert.init_half_width,
            timeout_terminal: p.expert.timeout == TimeoutRule::Terminal,
            start_deg: p.arm.start_deg,
            start_state: StartState { elbow, hand, phi, factors },
            max_moves: p.arm.max_moves,
            n_tasks,
            centres,
            radii,
            learnable,
            unreachable,
            state_rbf,
            move_rbf: Rbf2::square(-half, half, p.predictor.move_rbf_sigma_deg),
            noise: p.expert.noise,
            move_range: p.expert.move_range_deg,
            rates: Rates { gamma: p.expert.gamma, critic: p.expert.critic_lr, actor: p.expert.actor_lr },
            tau: p.selector.tau,
            alpha: p.selector.alpha,
            predictor_gamma: p.predictor.gamma,
            sp_reached: p.predictor.state == PredictorState::Reached,
            trial_target: p.predictor.target == PredictorTarget::Trial,
            signal: p.predictor.signal,
            pi_window: p.predictor.window as usize,
            eval_every: p.evaluation.every,
            eval_trials: p.evaluation.trials,
            criterion: p.evaluation.criterion,
            touch_probability: p.environment.touch_probability,
        }
    }

    /// A trial's start posture under `rule`: the fixed one, or α then β
    /// drawn uniformly from the joint range on `rng`.
    #[inline]
    pub fn start_posture(&self, rule: StartPosture, rng: &mut Xoshiro256PlusPlus) -> [f64; 2] {
        match rule {
            StartPosture::Fixed => self.start_deg,
            StartPosture::Random => {
                let (lo, hi) = (self.geometry.joint_min, self.geometry.joint_max);
                let a = uniform_in(rng, lo, hi);
                let b = uniform_in(rng, lo, hi);
                [a, b]
            }
        }
    }

    /// The expert's noisy action from features `phi` (q₁ then q₂ drawn from
    /// `rng`) and the move it commands in degrees: Δ_j = (oⁿ_j − 0.5) · range.
    #[inline]
    pub fn explore(
        &self,
        expert: &Expert,
        phi: &[f64; crate::model::rbf::NF],
        rng: &mut Xoshiro256PlusPlus,
    ) -> (Action, [f64; 2]) {
        self.perturb(expert.output(phi), rng)
    }

    /// The noisy action around noise-free outputs `out` (q₁ then q₂ drawn
    /// from `rng`) and the move it commands, as [`Model::explore`].
    #[inline]
    pub fn perturb(&self, out: [f64; 2], rng: &mut Xoshiro256PlusPlus) -> (Action, [f64; 2]) {
        let q0 = uniform_in(rng, -self.noise, self.noise);
        let q1 = uniform_in(rng, -self.noise, self.noise);
        let noisy = [(out[0] + q0).clamp(0.0, 1.0), (out[1] + q1).clamp(0.0, 1.0)];
        let step = [self.step_of(noisy[0]), self.step_of(noisy[1])];
        (Action { out, noisy }, step)
    }

    /// The move in degrees commanded by an actor output.
    #[inline]
    pub fn step_of(&self, output: f64) -> f64 {
        (output - 0.5) * self.move_range
    }

    /// Whether the hand at `hand` touches task `task`'s object.
    #[inline]
    pub fn touches(&self, hand: [f64; 2], task: usize) -> bool {
        crate::model::kinematics::inside(hand, self.centres[task], self.radii[task])
    }
}

/// A posture's derived state: elbow, hand and RBF features.
#[derive(Clone, Debug, PartialEq)]
pub struct StartState {
    /// Elbow position.
    pub elbow: [f64; 2],
    /// Hand position.
    pub hand: [f64; 2],
    /// φ(s).
    pub phi: [f64; NF],
    /// The two 1-D Gaussians whose outer product is φ(s) (`Rbf1::eval` of
    /// each angle).
    pub factors: [[f64; GRID]; 2],
}

/// What a chunk's systems and the application exchange: what to record
/// (set by the application) and, through order-independent atomics (a flag
/// and counters, so no system serialises on them), what the systems report
/// back (records pending, replications finished, frozen moves).
#[derive(Resource, Debug, Default)]
pub struct Exchange {
    /// Some outbox holds records.
    pub outbox_pending: AtomicBool,
    /// Replications that finished their run.
    pub finished: AtomicU32,
    /// Whether trial records are collected.
    pub record_trials: bool,
    /// Collect move records for one training trial in this many (0: none).
    pub record_moves_every: u64,
    /// Training moves made as frozen trials, without the lane kernel
    /// (docs/model.md §7; a measure of the shortcut, not part of any result).
    pub frozen_moves: AtomicU64,
}

impl Exchange {
    /// Whether the moves of 1-based trial `trial` are recorded.
    #[inline]
    pub fn records_moves_of(&self, trial: u64) -> bool {
        self.record_moves_every > 0 && trial.is_multiple_of(self.record_moves_every)
    }

    /// Pushes a move record of the arm and raises the pending flag.
    #[inline]
    pub fn record_move(&self, outbox: &mut crate::components::Outbox, record: crate::records::MoveRecord) {
        outbox.0.push(crate::records::Record::Move(record));
        self.outbox_pending.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}
