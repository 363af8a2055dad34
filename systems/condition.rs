//! The experimental conditions: which signal drives the selector (docs/model.md §4).

use serde::{Deserialize, Serialize};

/// A condition of an experiment: the predictor whose signal reinforces the
/// selector, or `random` selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Condition {
    /// Task Predictor: one expected success per task.
    #[serde(rename = "tp")]
    Tp,
    /// State Predictor: success predicted from the state RBF.
    #[serde(rename = "sp")]
    Sp,
    /// State-Action Predictor: success predicted from state and move RBFs.
    #[serde(rename = "sap")]
    Sap,
    /// State Predictor trained by TD.
    #[serde(rename = "sp-td")]
    SpTd,
    /// State-Action Predictor trained by SARSA-style TD.
    #[serde(rename = "sap-td")]
    SapTd,
    /// Uniform task choice, no predictor: the floor every IM signal must beat.
    #[serde(rename = "random")]
    Random,
    /// Task Predictor with prediction improvement over windows of W trials.
    #[serde(rename = "tp-pi")]
    TpPi,
}

impl Condition {
    /// Every condition, in the order tables list them.
    pub const ALL: [Condition; 7] = [
        Condition::Sap,
        Condition::Sp,
        Condition::SapTd,
        Condition::SpTd,
        Condition::Tp,
        Condition::Random,
        Condition::TpPi,
    ];

    /// The condition's name as written in configs, paths and seeds.
    pub fn name(self) -> &'static str {
        match self {
            Condition::Tp => "tp",
            Condition::Sp => "sp",
            Condition::Sap => "sap",
            Condition::SpTd => "sp-td",
            Condition::SapTd => "sap-td",
            Condition::Random => "random",
            Condition::TpPi => "tp-pi",
        }
    }

    /// Whether the condition has a predictor (and so a learning rate η_p).
    pub fn has_predictor(self) -> bool {
        !matches!(self, Condition::Random)
    }

    /// η_p as this condition uses it: `lr`, or 0 for a condition without a
    /// predictor, so that its seeds and log paths do not depend on an unused rate.
    pub fn predictor_lr(self, lr: f64) -> f64 {
        if self.has_predictor() { lr } else { 0.0 }
    }

    /// The rule for a resolved cell's η_p (an experiment's cells, a
    /// checkpoint manifest's job): [`crate::params::check_predictor_lr`],
    /// stored as 0 rather than −0, and 0 for a condition without a predictor.
    pub fn check_predictor_lr(self, key: &str, lr: f64) -> Result<(), String> {
        crate::params::check_predictor_lr(key, lr)?;
        if lr.is_sign_negative() || lr != self.predictor_lr(lr) {
            let want = if self.has_predictor() { "in [0, 1]" } else { "0" };
            return Err(format!("{key} must be {want} for {self}, got {}", crate::params::short_number(lr)));
        }
        Ok(())
    }
}

impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Condition {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Condition::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Condition::ALL.iter().map(|c| c.name()).collect();
            format!("unknown condition '{s}' (expected one of: {})", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for c in Condition::ALL {
            assert_eq!(c.name().parse::<Condition>().unwrap(), c);
        }
        let err = "tp2".parse::<Condition>().unwrap_err();
        assert!(err.contains("unknown condition 'tp2'") && err.contains("sap-td"));
    }
}
