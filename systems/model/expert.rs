//! The actor-critic expert (docs/model.md §2): a linear critic and a two-unit logistic
//! actor over the state RBF, trained by TD(0).

use super::lanes::{axpy, dot};
use super::rbf::NF;

/// The standard logistic function 1 / (1 + e⁻ˣ).
#[inline]
pub fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + libm::exp(-x))
}

/// The learning constants of an expert.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    /// TD discount γ.
    pub gamma: f64,
    /// Critic learning rate η_c.
    pub critic: f64,
    /// Actor learning rate η_a.
    pub actor: f64,
}

/// The outcome of one actor pass: the noise-free outputs o and the noisy
/// outputs oⁿ actually executed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Action {
    /// Noise-free outputs o_j.
    pub out: [f64; 2],
    /// Executed outputs oⁿ_j = clamp(o_j + q_j, 0, 1).
    pub noisy: [f64; 2],
}

/// One expert's weights: the critic v, the actor w (one row per joint) and
/// the actor biases b. All start at zero (docs/model.md §2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Expert {
    /// Critic weights v.
    pub critic: [f64; NF],
    /// Actor weights w, one row per joint.
    pub actor: [[f64; NF]; 2],
    /// Actor biases b.
    pub bias: [f64; 2],
}

impl Default for Expert {
    fn default() -> Self {
        Self { critic: [0.0; NF], actor: [[0.0; NF]; 2], bias: [0.0; 2] }
    }
}

impl Expert {
    /// The critic's value V = v·φ.
    #[inline]
    pub fn value(&self, phi: &[f64; NF]) -> f64 {
        dot(&self.critic, phi)
    }

    /// Whether every weight is finite.
    pub fn is_finite(&self) -> bool {
        super::lanes::all_finite(&self.critic)
            && super::lanes::all_finite(self.actor.as_flattened())
            && super::lanes::all_finite(&self.bias)
    }

    /// The actor's noise-free outputs o_j = logistic(b_j + w_j·φ).
    #[inline]
    pub fn output(&self, phi: &[f64; NF]) -> [f64; 2] {
        [logistic(self.bias[0] + dot(&self.actor[0], phi)), logistic(self.bias[1] + dot(&self.actor[1], phi))]
    }

    /// The TD update for one move from state features `phi` with TD error
    /// `delta`: v += η_c δ φ; w_j += η_a δ (oⁿ_j − o_j) o_j (1 − o_j) φ; b_j
    /// the same with input 1. Each factor is multiplied left to right.
    #[inline]
    pub fn learn(&mut self, phi: &[f64; NF], delta: f64, action: &Action, rates: &Rates) {
        axpy(&mut self.critic, rates.critic * delta, phi);
        for j in 0..2 {
            let o = action.out[j];
            let c = rates.actor * delta * (action.noisy[j] - o) * o * (1.0 - o);
            axpy(&mut self.actor[j], c, phi);
            self.bias[j] += c;
        }
    }
}

/// The TD error δ = R + γ V(s') − V(s).
#[inline]
pub fn td_error(reward: f64, gamma: f64, next_value: f64, value: f64) -> f64 {
    reward + gamma * next_value - value
}

#[cfg(test)]
mod tests {
    use super::*;

    const RATES: Rates = Rates { gamma: 0.9, critic: 0.08, actor: 0.8 };

    #[test]
    fn zero_weights_give_half_outputs_and_zero_value() {
        let e = Expert::default();
        let phi = [0.3; NF];
        assert_eq!(e.output(&phi), [0.5, 0.5]);
        assert_eq!(e.value(&phi), 0.0);
        assert_eq!(logistic(0.0), 0.5);
        assert!((logistic(2.0) - 1.0 / (1.0 + libm::exp(-2.0))).abs() < 1e-16);
    }

    #[test]
    fn td_update_matches_hand_computation() {
        let mut e = Expert::default();
        let mut phi = [0.0; NF];
        phi[3] = 0.5;
        phi[40] = 0.25;
        // A touch: R = 1, V(s') = 0, V(s) = 0 → δ = 1.
        let delta = td_error(1.0, RATES.gamma, 0.0, e.value(&phi));
        assert_eq!(delta, 1.0);
        let action = Action { out: [0.5, 0.5], noisy: [0.6, 0.45] };
        e.learn(&phi, delta, &action, &RATES);
        // v_i = 0.08 · 1 · φ_i
        assert_eq!(e.critic[3], 0.08 * 0.5);
        assert_eq!(e.critic[40], 0.08 * 0.25);
        // c_0 = 0.8 · 1 · (0.6 − 0.5) · 0.5 · 0.5 = 0.02; c_1 = 0.8 · (−0.05) · 0.25 = −0.01
        let c0 = 0.8 * 1.0 * (0.6 - 0.5) * 0.5 * 0.5;
        let c1 = 0.8 * 1.0 * (0.45 - 0.5) * 0.5 * 0.5;
        assert!((c0 - 0.02f64).abs() < 1e-15 && (c1 + 0.01f64).abs() < 1e-15);
        assert_eq!(e.actor[0][3], c0 * 0.5);
        assert_eq!(e.actor[1][40], c1 * 0.25);
        assert_eq!(e.bias, [c0, c1]);
        assert_eq!(e.actor[0][0], 0.0);
        // The critic now values the state: V = 0.08·(0.25 + 0.0625).
        assert!((e.value(&phi) - 0.08 * 0.3125).abs() < 1e-16);
        // A bootstrapped step: δ = 0 + 0.9·0.5 − 0.2.
        assert!((td_error(0.0, 0.9, 0.5, 0.2) - 0.25).abs() < 1e-16);
    }
}
