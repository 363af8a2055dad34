//! What `imsim resume` accepts from a checkpoint manifest: the job it
//! holds goes through the validation the command line and a config or
//! experiment file get ([`validate`]), and every group file carries the
//! job's hash ([`crate::checkpoint::job_hash`]), so that a manifest edited
//! or replaced after its checkpoints were written is refused, not run.

use super::{Job, RunJob};
use crate::checkpoint;
use crate::config::MAX_TRIALS;
use crate::error::{Error, Result};
use imsim_systems::params::{MAX_PREDICTOR_LR, short_number};
use std::path::Path;

/// Reads the manifest of `out`'s checkpoints and validates its job.
pub fn read(out: &Path) -> Result<Job> {
    let job: Job = checkpoint::read_manifest(out)?;
    validate(&job).map_err(|why| {
        Error::Input(format!(
            "checkpoint manifest {}: {why}; imsim never writes such a job (was the file edited?): restore it, or start over with --force",
            checkpoint::manifest_file(&checkpoint::dir_of(out)).display()
        ))
    })?;
    Ok(job)
}

/// Checks a job as its command would have: the parameters as a config
/// file's, the counts and ranges as the command line's options.
pub fn validate(job: &Job) -> std::result::Result<(), String> {
    match job {
        Job::Run(run) => validate_run(run),
        Job::Experiment(e) => {
            e.experiment.validate()?;
            at_least_one("group_size", e.group_size as u64)
        }
    }
}

/// The checks of `imsim run`'s options and configuration, for a [`RunJob`].
fn validate_run(job: &RunJob) -> std::result::Result<(), String> {
    job.params.validate().map_err(|e| e.to_string())?;
    let lr = job.predictor_lr;
    let in_range = lr.is_finite() && lr.is_sign_positive() && lr <= MAX_PREDICTOR_LR;
    if !in_range || (!job.condition.has_predictor() && lr != 0.0) {
        return Err(format!(
            "predictor_lr must be in [0, {MAX_PREDICTOR_LR}] (0 for {}), got {}",
            job.condition,
            short_number(lr)
        ));
    }
    at_least_one("replications", u64::from(job.replications))?;
    if job.trials == 0 || job.trials > MAX_TRIALS {
        return Err(format!("trials must be in [1, {MAX_TRIALS}], got {}", job.trials));
    }
    if let Some(s) = job.shard
        && (s.k == 0 || s.k > s.n || s.n > job.replications)
    {
        return Err(format!(
            "shard must be K/N with 1 <= K <= N <= replications ({}), got {}/{}",
            job.replications, s.k, s.n
        ));
    }
    at_least_one("log_every", job.log_every)?;
    at_least_one("group_size", job.group_size as u64)
}

fn at_least_one(key: &str, value: u64) -> std::result::Result<(), String> {
    if value == 0 { Err(format!("{key} must be >= 1, got 0")) } else { Ok(()) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::Shard;
    use crate::log::LogLevel;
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
        assert_eq!(validate(&Job::Run(job())), Ok(()));
        type Tamper = fn(&mut RunJob);
        let cases: [(Tamper, &str); 10] = [
            (|j| j.replications = 0, "replications must be >= 1, got 0"),
            (|j| j.shard = Some(Shard { k: 3, n: 2 }), "shard must be K/N with 1 <= K <= N"),
            (|j| j.shard = Some(Shard { k: 1, n: 0 }), "shard must be K/N"),
            (|j| j.shard = Some(Shard { k: 1, n: 5 }), "<= replications (4), got 1/5"),
            (|j| j.params.objects.clear(), "objects must be a list of 1 to 8"),
            (|j| j.params.evaluation.every = 0, "evaluation.every must be >= 1, got 0"),
            (|j| j.params.selector.tau = -1.0, "selector.tau must be > 0, got -1"),
            (|j| j.predictor_lr = -0.0, "predictor_lr must be in [0, 1] (0 for tp), got -0"),
            (|j| j.trials = 0, "trials must be in [1, 1000000000000], got 0"),
            (|j| j.group_size = 0, "group_size must be >= 1, got 0"),
        ];
        for (tamper, expected) in cases {
            let mut j = job();
            tamper(&mut j);
            let e = validate(&Job::Run(j)).unwrap_err();
            assert!(e.contains(expected), "{expected}: {e}");
        }
        let mut random = job();
        random.condition = Condition::Random;
        assert!(validate(&Job::Run(random)).unwrap_err().contains("(0 for random), got 0.05"));
    }
}
