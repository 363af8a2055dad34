//! Every constant of docs/model.md §1–§5 as a configuration field, with validation.
//!
//! The single source of the defaults is the embedded `default.toml` (the
//! paper's setting); [`Params::default`] parses it. A configuration file
//! overrides any subset of its keys (see the application's config loader);
//! unknown keys are rejected by name.

use serde::{Deserialize, Serialize};

/// The embedded default configuration (the paper's setting), as TOML.
pub const DEFAULT_TOML: &str = include_str!("default.toml");

/// The whole model configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm and the trial (docs/model.md §1).
    pub arm: ArmParams,
    /// The objects, one per task, in task order (docs/model.md §1).
    pub objects: Vec<ObjectParams>,
    /// The actor-critic experts (docs/model.md §2).
    pub expert: ExpertParams,
    /// The softmax selector (docs/model.md §3).
    pub selector: SelectorParams,
    /// The predictors (docs/model.md §4).
    pub predictor: PredictorParams,
    /// Competence evaluation (docs/model.md §5).
    pub evaluation: EvaluationParams,
    /// Environment variants (docs/model.md §4).
    pub environment: EnvironmentParams,
}

/// How each trial's start posture is set (docs/model.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StartPosture {
    /// Always `start_deg` (default).
    Fixed,
    /// (α, β) drawn uniformly from the joint square at each trial start.
    Random,
}

/// What V(s') is at the time-out (docs/model.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeoutRule {
    /// Bootstrapped as usual (default).
    Bootstrap,
    /// Treated as terminal: V(s') = 0.
    Terminal,
}

/// Which state the State Predictor `sp` reads (docs/model.md §4, reading H1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PredictorState {
    /// φ(s), the state the move starts from (default).
    #[default]
    Before,
    /// φ(s′), the state the move reaches.
    Reached,
}

/// What `sp` and `sap` learn towards (docs/model.md §4, reading H3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PredictorTarget {
    /// Whether this move ends in a success (default).
    #[default]
    Move,
    /// Whether the trial ends in a success, for every move of the trial.
    Trial,
}

/// Which of a trial's predictions makes the selector's reinforcement R_s
/// for `sp`, `sap`, `sp-td` and `sap-td` (docs/model.md §3, §4, reading H2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PredictorSignal {
    /// p = y of the trial's last move; R_s = 1 − p after a success (default).
    #[default]
    Last,
    /// p = y of the trial's first move; R_s = 1 − p after a success.
    First,
    /// R_s = the mean |target − y| over the trial's moves, touch or not.
    MeanError,
}

/// Whether `x` is its type's default (a reading at its default is left out
/// of the serialized configuration, so the default's jobs keep their bytes).
fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}

/// Where evaluation trials start (docs/model.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvalStart {
    /// By the training rule `arm.start` (default).
    Training,
    /// Always at `arm.start_deg`.
    Fixed,
    /// Drawn uniformly from the joint square (the evaluation trial's stream).
    Random,
}

/// A task's difficulty class (docs/model.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskClass {
    /// Learnable quickly.
    Easy,
    /// Learnable, at least 3× slower than the easy tasks.
    Difficult,
    /// Unreachable from every posture.
    Impossible,
}

impl TaskClass {
    /// Whether the competence criterion counts this task (easy and difficult).
    pub fn learnable(self) -> bool {
        !matches!(self, TaskClass::Impossible)
    }

    /// The lower-case name used in configs and tables.
    pub fn name(self) -> &'static str {
        match self {
            TaskClass::Easy => "easy",
            TaskClass::Difficult => "difficult",
            TaskClass::Impossible => "impossible",
        }
    }
}

/// The arm and the trial (docs/model.md §1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmParams {
    /// Upper-arm length L1 (default: 0.5).
    pub upper_length: f64,
    /// Forearm length L2 (default: 0.5).
    pub fore_length: f64,
    /// [lowest, highest] joint angle in degrees, both joints (default: [0, 180]).
    pub joint_range_deg: [f64; 2],
    /// Start posture rule (default: fixed).
    pub start: StartPosture,
    /// (α, β) of the fixed start posture in degrees (default: [90, 90]).
    pub start_deg: [f64; 2],
    /// Moves after which a trial times out (default: 20).
    pub max_moves: u32,
}

/// One object: a circle and its declared class (docs/model.md §1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectParams {
    /// Centre x.
    pub x: f64,
    /// Centre y.
    pub y: f64,
    /// Radius.
    pub r: f64,
    /// Declared class; `imsim calibrate` checks it.
    pub class: TaskClass,
}

/// The actor-critic experts (docs/model.md §2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpertParams {
    /// Width σ of the state RBF in degrees (default: 7).
    pub rbf_sigma_deg: f64,
    /// Exploration noise half-width: q ~ U[−noise, noise] (default: 0.1).
    pub noise: f64,
    /// Move range in degrees: Δ = (oⁿ − 0.5) · range (default: 50).
    pub move_range_deg: f64,
    /// TD discount γ (default: 0.9).
    pub gamma: f64,
    /// Critic learning rate η_c (default: 0.08).
    pub critic_lr: f64,
    /// Actor learning rate η_a (default: 0.8).
    pub actor_lr: f64,
    /// Initial weights are drawn from U[−w, w) on the training stream at
    /// spawn; 0 keeps them all zero (default: 0).
    pub init_half_width: f64,
    /// V(s') at the time-out (default: bootstrap).
    pub timeout: TimeoutRule,
}

/// The softmax selector (docs/model.md §3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelectorParams {
    /// Softmax temperature τ (default: 0.01).
    pub tau: f64,
    /// Selector learning rate α (default: 0.35).
    pub alpha: f64,
}

/// The predictors (docs/model.md §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredictorParams {
    /// η_p used when a command gives none (default: 0.05).
    pub lr: f64,
    /// Discount γ_p of the TD predictors (default: 0.99).
    pub gamma: f64,
    /// Width of the move RBF ψ in degrees (default: 25/9).
    pub move_rbf_sigma_deg: f64,
    /// Window W of `tp-pi`, in trials of one task (default: 20).
    pub window: u32,
    /// The state `sp` reads (default: before).
    #[serde(default, skip_serializing_if = "is_default")]
    pub state: PredictorState,
    /// What `sp` and `sap` learn towards (default: move).
    #[serde(default, skip_serializing_if = "is_default")]
    pub target: PredictorTarget,
    /// Which prediction of a trial reinforces the selector (default: last).
    #[serde(default, skip_serializing_if = "is_default")]
    pub signal: PredictorSignal,
}

/// Competence evaluation (docs/model.md §5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationParams {
    /// Training trials between evaluations (default: 1000).
    pub every: u64,
    /// Evaluation trials per task (default: 20).
    pub trials: u32,
    /// Performance every learnable task must reach (default: 0.95).
    pub criterion: f64,
    /// Start posture of evaluation trials (default: training).
    pub start: EvalStart,
}

/// Environment variants (docs/model.md §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentParams {
    /// ρ: probability that a touch is a success (default: 1).
    pub touch_probability: f64,
}

impl Default for Params {
    fn default() -> Self {
        toml::from_str(DEFAULT_TOML).expect("the embedded default.toml is valid")
    }
}

/// A rejected configuration value: the field, the allowed range and the value.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamsError {
    /// Dotted field name, e.g. `selector.tau`.
    pub field: String,
    /// What is allowed, e.g. `> 0`.
    pub allowed: String,
    /// The rejected value as written.
    pub got: String,
}

impl std::fmt::Display for ParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} must be {}, got {}", self.field, self.allowed, self.got)
    }
}

impl std::error::Error for ParamsError {}

/// The most tasks a configuration may declare (one expert each).
pub const MAX_TASKS: usize = crate::model::MAX_TASKS;

/// The largest `arm.max_moves` (the paper's is 20).
pub const MAX_MOVES: u32 = 1000;

/// The largest `evaluation.trials` (the paper's is 20).
pub const MAX_EVAL_TRIALS: u32 = 1000;

/// The most arm moves one expert's evaluation may take,
/// `evaluation.trials × arm.max_moves` (the paper's: 400). An evaluation
/// runs inside one move of the run, which a Ctrl-C does not cut; this keeps
/// every move short (under about a second for a world of 64 replications).
pub const MAX_EVAL_MOVES: u64 = 20_000;

/// The largest predictor learning rate η_p (the paper's sweep ends at 0.1).
pub const MAX_PREDICTOR_LR: f64 = 1.0;

/// The one rule for a predictor learning rate η_p as a user gives it
/// (`--predictor-lr`, an experiment's `predictor_lrs`): finite and in
/// [0, [`MAX_PREDICTOR_LR`]]; the error names `key`. −0 passes (it reads
/// as 0). A resolved cell's η_p also goes through
/// [`crate::Condition::check_predictor_lr`].
pub fn check_predictor_lr(key: &str, lr: f64) -> Result<(), String> {
    if lr.is_finite() && (0.0..=MAX_PREDICTOR_LR).contains(&lr) {
        Ok(())
    } else {
        Err(format!("{key} must be in [0, {MAX_PREDICTOR_LR}], got {}", short_number(lr)))
    }
}

/// `x` in its shortest round-trip form: Rust's plain decimal form when it
/// is short (`0.05`), else the shorter exponent form (`1e308` rather than
/// 309 digits). For messages and file names.
pub fn short_number(x: f64) -> String {
    let plain = x.to_string();
    let exponent = format!("{x:e}");
    if plain.len() <= 12 || plain.len() <= exponent.len() { plain } else { exponent }
}

struct Checker {
    first: Option<ParamsError>,
}

impl Checker {
    fn fail(&mut self, field: &str, allowed: &str, got: impl std::fmt::Display) {
        if self.first.is_none() {
            self.first = Some(ParamsError {
                field: field.to_string(),
                allowed: allowed.to_string(),
                got: got.to_string(),
            });
        }
    }

    fn finite(&mut self, field: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(field, "a finite number", short_number(v));
            return false;
        }
        true
    }

    fn positive(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v <= 0.0 {
            self.fail(field, "> 0", short_number(v));
        }
    }

    fn non_negative(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v < 0.0 {
            self.fail(field, ">= 0", short_number(v));
        }
    }

    fn within(&mut self, field: &str, v: f64, lo: f64, hi: f64, lo_open: bool) {
        let ok = if lo_open { v > lo } else { v >= lo } && v <= hi;
        if self.finite(field, v) && !ok {
            let range = if lo_open { format!("in ({lo}, {hi}]") } else { format!("in [{lo}, {hi}]") };
            self.fail(field, &range, short_number(v));
        }
    }
}

impl Params {
    /// Checks every value against its allowed range; the first violation is
    /// returned, naming the field, the range and the value.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let mut c = Checker { first: None };
        let a = &self.arm;
        c.positive("arm.upper_length", a.upper_length);
        c.positive("arm.fore_length", a.fore_length);
        let [lo, hi] = a.joint_range_deg;
        if c.finite("arm.joint_range_deg[0]", lo) && c.finite("arm.joint_range_deg[1]", hi) && lo >= hi {
            c.fail("arm.joint_range_deg", "[low, high] with low < high", format!("[{lo}, {hi}]"));
        }
        for (i, s) in a.start_deg.iter().enumerate() {
            c.within(&format!("arm.start_deg[{i}]"), *s, lo, hi, false);
        }
        if a.max_moves == 0 {
            c.fail("arm.max_moves", ">= 1", 0);
        } else if a.max_moves > MAX_MOVES {
            c.fail("arm.max_moves", &format!("in [1, {MAX_MOVES}]"), a.max_moves);
        }
        let n = self.objects.len();
        if n == 0 || n > MAX_TASKS {
            c.fail(
                "objects",
                &format!("a list of 1 to {MAX_TASKS} objects (one expert each)"),
                format!("{n} objects"),
            );
        }
        for (i, o) in self.objects.iter().enumerate() {
            c.finite(&format!("objects[{i}].x"), o.x);
            c.finite(&format!("objects[{i}].y"), o.y);
            c.positive(&format!("objects[{i}].r"), o.r);
        }
        if n > 0 && !self.objects.iter().any(|o| o.class.learnable()) {
            c.fail("objects", "a list with at least one easy or difficult object", "only impossible ones");
        }
        let e = &self.expert;
        c.positive("expert.rbf_sigma_deg", e.rbf_sigma_deg);
        c.within("expert.noise", e.noise, 0.0, 0.5, false);
        c.positive("expert.move_range_deg", e.move_range_deg);
        c.within("expert.gamma", e.gamma, 0.0, 1.0, false);
        c.non_negative("expert.critic_lr", e.critic_lr);
        c.non_negative("expert.actor_lr", e.actor_lr);
        c.within("expert.init_half_width", e.init_half_width, 0.0, 1.0, false);
        c.positive("selector.tau", self.selector.tau);
        c.within("selector.alpha", self.selector.alpha, 0.0, 1.0, true);
        let p = &self.predictor;
        c.non_negative("predictor.lr", p.lr);
        if p.lr > MAX_PREDICTOR_LR {
            c.fail("predictor.lr", &format!("in [0, {MAX_PREDICTOR_LR}]"), short_number(p.lr));
        }
        c.within("predictor.gamma", p.gamma, 0.0, 1.0, false);
        c.positive("predictor.move_rbf_sigma_deg", p.move_rbf_sigma_deg);
        let max_window = crate::model::improvement::MAX_WINDOW;
        if p.window == 0 || p.window as usize > max_window {
            c.fail("predictor.window", &format!("in [1, {max_window}]"), p.window);
        }
        if p.signal == PredictorSignal::MeanError && p.target == PredictorTarget::Trial {
            c.fail(
                "predictor.signal",
                "\"last\" or \"first\" with predictor.target = \"trial\"",
                "\"mean-error\"",
            );
        }
        let v = &self.evaluation;
        if v.every == 0 {
            c.fail("evaluation.every", ">= 1", 0);
        }
        if v.trials == 0 {
            c.fail("evaluation.trials", ">= 1", 0);
        } else if v.trials > MAX_EVAL_TRIALS {
            c.fail("evaluation.trials", &format!("in [1, {MAX_EVAL_TRIALS}]"), v.trials);
        }
        let eval_moves = u64::from(v.trials) * u64::from(a.max_moves);
        if eval_moves > MAX_EVAL_MOVES {
            c.fail(
                "evaluation.trials × arm.max_moves",
                &format!("<= {MAX_EVAL_MOVES} (the arm moves of one expert's evaluation)"),
                format!("{} × {} = {eval_moves}", v.trials, a.max_moves),
            );
        }
        c.within("evaluation.criterion", v.criterion, 0.0, 1.0, true);
        c.within("environment.touch_probability", self.environment.touch_probability, 0.0, 1.0, false);
        c.first.map_or(Ok(()), Err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_spec_values_and_valid() {
        let p = Params::default();
        p.validate().unwrap();
        assert_eq!(p.objects.len(), 8);
        assert_eq!(p.objects[2].x, -0.075);
        assert_eq!(p.expert.rbf_sigma_deg, 7.0);
        assert_eq!(p.expert.actor_lr, 0.8);
        assert_eq!(p.selector.tau, 0.01);
        assert_eq!(p.predictor.move_rbf_sigma_deg, 25.0 / 9.0);
        assert_eq!(p.evaluation.every, 1000);
        assert_eq!(p.arm.start, StartPosture::Fixed);
    }

    #[test]
    fn rejections_name_field_range_and_value() {
        let mut p = Params::default();
        p.selector.tau = 0.0;
        assert_eq!(p.validate().unwrap_err().to_string(), "selector.tau must be > 0, got 0");
        let mut p = Params::default();
        p.selector.alpha = 1.5;
        assert_eq!(p.validate().unwrap_err().to_string(), "selector.alpha must be in (0, 1], got 1.5");
        let mut p = Params::default();
        p.expert.critic_lr = f64::NAN;
        assert_eq!(
            p.validate().unwrap_err().to_string(),
            "expert.critic_lr must be a finite number, got NaN"
        );
        let mut p = Params::default();
        p.objects[3].r = -0.1;
        assert_eq!(p.validate().unwrap_err().to_string(), "objects[3].r must be > 0, got -0.1");
        let mut p = Params::default();
        p.arm.max_moves = u32::MAX;
        assert_eq!(
            p.validate().unwrap_err().to_string(),
            "arm.max_moves must be in [1, 1000], got 4294967295"
        );
        let mut p = Params::default();
        p.evaluation.trials = 4_000_000_000;
        assert_eq!(
            p.validate().unwrap_err().to_string(),
            "evaluation.trials must be in [1, 1000], got 4000000000"
        );
        let mut p = Params::default();
        (p.evaluation.trials, p.arm.max_moves) = (1000, 21);
        assert_eq!(
            p.validate().unwrap_err().to_string(),
            "evaluation.trials × arm.max_moves must be <= 20000 (the arm moves of one expert's evaluation), got 1000 × 21 = 21000"
        );
        (p.evaluation.trials, p.arm.max_moves) = (1000, 20);
        p.validate().unwrap();
        p.predictor.lr = 1e308;
        assert_eq!(p.validate().unwrap_err().to_string(), "predictor.lr must be in [0, 1], got 1e308");
        let mut p = Params::default();
        p.objects.clear();
        assert!(p.validate().unwrap_err().to_string().starts_with("objects must be a list of 1 to 8"));
    }
}
