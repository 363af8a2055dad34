//! The representative replication of each condition (the one Figures 4–5
//! draw): what ranking one needs to know of each replication ([`RepKey`]),
//! read from a `replications.csv` or made from its rows, and the median by
//! trials to criterion ([`representatives`]).

use crate::error::{Error, Result};
use crate::report::results::ReplicationResult;
use imsim_systems::Condition;
use std::cmp::Ordering;
use std::path::Path;

/// What picking a representative replication needs to know of each.
#[derive(Clone, Debug, PartialEq)]
pub struct RepKey {
    /// Condition.
    pub condition: Condition,
    /// Predictor learning rate η_p.
    pub predictor_lr: f64,
    /// Replication index within its cell.
    pub replication: u32,
    /// Trials to criterion, if reached.
    pub trials_to_criterion: Option<u64>,
    /// Mean final performance of the learnable tasks.
    pub final_learnable_mean: f64,
}

impl From<&ReplicationResult> for RepKey {
    fn from(r: &ReplicationResult) -> Self {
        Self {
            condition: r.condition,
            predictor_lr: r.predictor_lr,
            replication: r.replication,
            trials_to_criterion: r.trials_to_criterion,
            final_learnable_mean: r.final_learnable_mean,
        }
    }
}

/// Reads the [`RepKey`]s of a `replications.csv` (as `imsim run` and
/// `imsim experiment` write it), columns found by name.
pub fn read_rep_keys(path: &Path) -> Result<Vec<RepKey>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable("", path, e))?;
    let name = path.display();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |c: &str| {
        header.iter().position(|h| *h == c).ok_or_else(|| Error::Input(format!("{name}: no column `{c}`")))
    };
    let cols = [
        col("condition")?,
        col("predictor_lr")?,
        col("replication")?,
        col("trials_to_criterion")?,
        col("final_learnable_mean")?,
    ];
    let mut keys = Vec::new();
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = |what: &str| Error::Input(format!("{name}: line {}: bad {what}", i + 2));
        let get = |c: usize| f.get(cols[c]).copied().unwrap_or("");
        keys.push(RepKey {
            condition: get(0).parse().map_err(|_| bad("condition"))?,
            predictor_lr: get(1).parse().map_err(|_| bad("predictor_lr"))?,
            replication: get(2).parse().map_err(|_| bad("replication"))?,
            trials_to_criterion: match get(3) {
                "" => None,
                t => Some(t.parse().map_err(|_| bad("trials_to_criterion"))?),
            },
            final_learnable_mean: get(4).parse().map_err(|_| bad("final_learnable_mean"))?,
        });
    }
    Ok(keys)
}

/// The representative replication of each condition, in order of first
/// appearance: the median by trials to criterion over all of the
/// condition's replications (every η_p), the lower median for an even count.
/// Replications that never reached the criterion rank after those that did,
/// by final learnable performance, best first; ties go by η_p, then index.
/// Returns indices into `keys`.
pub fn representatives(keys: &[RepKey]) -> Vec<usize> {
    let mut conditions: Vec<Condition> = Vec::new();
    for k in keys {
        if !conditions.contains(&k.condition) {
            conditions.push(k.condition);
        }
    }
    conditions
        .into_iter()
        .map(|c| {
            let mut of: Vec<usize> = (0..keys.len()).filter(|&i| keys[i].condition == c).collect();
            of.sort_by(|&a, &b| rank(&keys[a], &keys[b]));
            of[(of.len() - 1) / 2]
        })
        .collect()
}

fn rank(a: &RepKey, b: &RepKey) -> Ordering {
    let ttc = |k: &RepKey| k.trials_to_criterion.unwrap_or(u64::MAX);
    ttc(a)
        .cmp(&ttc(b))
        .then(b.final_learnable_mean.total_cmp(&a.final_learnable_mean))
        .then(a.predictor_lr.total_cmp(&b.predictor_lr))
        .then(a.replication.cmp(&b.replication))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(condition: Condition, lr: f64, k: u32, ttc: Option<u64>, perf: f64) -> RepKey {
        RepKey {
            condition,
            predictor_lr: lr,
            replication: k,
            trials_to_criterion: ttc,
            final_learnable_mean: perf,
        }
    }

    #[test]
    fn the_representative_is_the_median_by_trials_to_criterion() {
        let keys = vec![
            key(Condition::Tp, 0.01, 0, Some(300), 1.0),
            key(Condition::Tp, 0.01, 1, Some(100), 1.0),
            key(Condition::Sp, 0.01, 0, None, 0.5),
            key(Condition::Tp, 0.02, 0, None, 0.9),
            key(Condition::Tp, 0.02, 1, Some(200), 1.0),
            key(Condition::Sp, 0.01, 1, None, 0.7),
            key(Condition::Sp, 0.01, 2, None, 0.6),
        ];
        // tp: 100, 200, 300, never → lower median 200 (index 4);
        // sp: none reached, ranked by final performance 0.7, 0.6, 0.5 → 0.6.
        assert_eq!(representatives(&keys), [4, 6]);
    }
}
