//! What `imsim resume` accepts from a checkpoint manifest: the job it
//! holds goes through the validation the command line and a config or
//! experiment file get ([`check_run`], [`check_experiment`]), and every
//! group file carries the job's hash ([`crate::runner::checkpoint::job_hash`]),
//! so that a manifest edited or replaced after its checkpoints were written
//! is refused, not run.

use super::experiment::ExperimentJob;
use super::run::RunJob;
use crate::config::MAX_TRIALS;

/// The checks of `imsim experiment`'s options and experiment file, for an
/// [`ExperimentJob`].
pub fn check_experiment(job: &ExperimentJob) -> Result<(), String> {
    job.experiment.validate()?;
    if let Some(s) = job.shard {
        s.check("shard", None)?;
    }
    at_least_one("group_size", job.group_size as u64)
}

/// The checks of `imsim run`'s options and configuration, for a [`RunJob`].
pub fn check_run(job: &RunJob) -> Result<(), String> {
    job.params.validate().map_err(|e| e.to_string())?;
    job.condition.check_predictor_lr("predictor_lr", job.predictor_lr)?;
    at_least_one("replications", u64::from(job.replications))?;
    if job.trials == 0 || job.trials > MAX_TRIALS {
        return Err(format!("trials must be in [1, {MAX_TRIALS}], got {}", job.trials));
    }
    if let Some(s) = job.shard {
        s.check("shard", Some(u64::from(job.replications)))?;
    }
    at_least_one("log_every", job.log_every)?;
    at_least_one("group_size", job.group_size as u64)
}

fn at_least_one(key: &str, value: u64) -> Result<(), String> {
    if value == 0 { Err(format!("{key} must be >= 1, got 0")) } else { Ok(()) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::LogLevel;
    use crate::outdir::shard::Shard;
    use imsim_systems::{Condition, Params};

    fn job() -> RunJob {
        RunJob {
            condition: Condition::Tp,
            predictor_lr: 0.05,
            replications: 4,
            trials: 100,
            shard: None,
            master_seed: 1,
            params: Params::default(),
            log: LogLevel::Summary,
            log_every: 1000,
            group_size: 64,
            checkpoint_every: 0,
        }
    }

    #[test]
    fn a_tampered_run_job_is_refused_naming_the_key() {
        assert_eq!(check_run(&job()), Ok(()));
        type Tamper = fn(&mut RunJob);
        let cases: [(Tamper, &str); 10] = [
            (|j| j.replications = 0, "replications must be >= 1, got 0"),
            (|j| j.shard = Some(Shard { k: 3, n: 2 }), "shard must be K/N with 1 <= K <= N"),
            (|j| j.shard = Some(Shard { k: 1, n: 0 }), "shard must be K/N"),
            (|j| j.shard = Some(Shard { k: 1, n: 5 }), "<= replications (4), got 1/5"),
            (|j| j.params.objects.clear(), "objects must be a list of 1 to 8"),
            (|j| j.params.evaluation.every = 0, "evaluation.every must be >= 1, got 0"),
            (|j| j.params.selector.tau = -1.0, "selector.tau must be > 0, got -1"),
            (|j| j.predictor_lr = -0.0, "predictor_lr must be in [0, 1] for tp, got -0"),
            (|j| j.trials = 0, "trials must be in [1, 1000000000000], got 0"),
            (|j| j.group_size = 0, "group_size must be >= 1, got 0"),
        ];
        for (tamper, expected) in cases {
            let mut j = job();
            tamper(&mut j);
            let e = check_run(&j).unwrap_err();
            assert!(e.contains(expected), "{expected}: {e}");
        }
        let mut random = job();
        random.condition = Condition::Random;
        assert!(check_run(&random).unwrap_err().contains("predictor_lr must be 0 for random, got 0.05"));
    }
}
