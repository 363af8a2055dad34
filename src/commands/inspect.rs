//! `imsim inspect FILE.mcap`: what a log holds, and the run's numbers
//! recomputed from its `/eval` channel alone.

use crate::cli::InspectArgs;
use crate::error::{Error, Result};
use crate::log::{
    ChannelSummary, EPOCH_NS, LogContents, LogIdentity, LogLevel, check_mcap_chunks, read_file,
    read_log_bytes, trials_to_criterion,
};
use crate::report::results::{ReplicationResult, table};
use serde::Serialize;
use std::fmt::Write as _;

/// What `inspect --json` prints.
#[derive(Debug, Serialize)]
pub struct Inspection {
    /// The file inspected.
    pub file: String,
    /// The replication the log belongs to.
    pub identity: LogIdentity,
    /// Version of imsim that wrote the log.
    pub imsim_version: String,
    /// Log level it was written at.
    pub level: LogLevel,
    /// `--log-every` of the run.
    pub log_every: u64,
    /// Messages in the file.
    pub messages: u64,
    /// Digest of the decoded messages, hex.
    pub digest: String,
    /// Every channel.
    pub channels: Vec<ChannelSummary>,
    /// Evaluations in `/eval`.
    pub evaluations: usize,
    /// Training trials at the last evaluation.
    pub trials: u64,
    /// Training moves at the last evaluation.
    pub moves: u64,
    /// Trials to criterion, recomputed from `/eval`.
    pub trials_to_criterion: Option<u64>,
    /// Performance per task at the last evaluation.
    pub final_performance: Vec<f64>,
    /// Mean final performance of the learnable tasks.
    pub final_learnable_mean: f64,
}

impl Inspection {
    /// The inspection of the log read from `file`.
    pub fn new(file: &str, log: &LogContents) -> Self {
        let last = log.evals.last();
        let n = last.map_or(0, |e| usize::from(e.n_tasks));
        let final_performance = last.map_or(Vec::new(), |e| e.performance[..n].to_vec());
        let learnable: Vec<f64> = final_performance
            .iter()
            .zip(&log.params.objects)
            .filter(|(_, o)| o.class.learnable())
            .map(|(p, _)| *p)
            .collect();
        Self {
            file: file.to_string(),
            identity: log.identity,
            imsim_version: log.imsim_version.clone(),
            level: log.level,
            log_every: log.log_every,
            messages: log.messages,
            digest: format!("{:016x}", log.digest),
            channels: log.channels.clone(),
            evaluations: log.evals.len(),
            trials: last.map_or(0, |e| e.trial),
            moves: last.map_or(0, |e| e.moves),
            trials_to_criterion: trials_to_criterion(&log.params, &log.evals),
            final_learnable_mean: learnable.iter().sum::<f64>() / learnable.len().max(1) as f64,
            final_performance,
        }
    }

    /// The human-readable report.
    pub fn text(&self) -> String {
        let id = &self.identity;
        let mut s = String::new();
        let _ = writeln!(s, "log          {}", self.file);
        let _ = writeln!(
            s,
            "replication  {} η_p={} #{} seed {} (imsim {}, level {}, log every {})",
            id.condition,
            id.predictor_lr,
            id.replication,
            id.seed,
            self.imsim_version,
            self.level,
            self.log_every
        );
        let _ = writeln!(s, "messages     {} (digest {})", self.messages, self.digest);
        let _ = writeln!(
            s,
            "{:<12}  {:<22}  {:<20}  {:>9}  {:>12}  {:>12}",
            "channel", "schema", "encoding", "messages", "first (s)", "last (s)"
        );
        let secs = |t: Option<u64>| t.map_or("-".to_string(), seconds);
        for c in &self.channels {
            let _ = writeln!(
                s,
                "{:<12}  {:<22}  {:<20}  {:>9}  {:>12}  {:>12}",
                c.topic,
                c.schema,
                format!("{}/{}", c.message_encoding, c.schema_encoding),
                c.messages,
                secs(c.first_time),
                secs(c.last_time)
            );
        }
        let _ = writeln!(
            s,
            "recomputed from /eval ({} evaluations, {} trials, {} moves; time is 50 ms per move):",
            self.evaluations, self.trials, self.moves
        );
        let row = ReplicationResult {
            condition: id.condition,
            predictor_lr: id.predictor_lr,
            replication: id.replication,
            seed: id.seed,
            trials_to_criterion: self.trials_to_criterion,
            final_learnable_mean: self.final_learnable_mean,
            final_performance: self.final_performance.clone(),
            first_touch: Vec::new(),
            trials: self.trials,
            moves: self.moves,
            digest: self.digest.clone(),
            fault: None,
        };
        s.push_str(&table(std::slice::from_ref(&row)));
        s
    }
}

/// A log time as seconds of simulated time (since [`EPOCH_NS`]); a time
/// before the epoch (a log not written by imsim's clock) is negative, not
/// wrapped around.
fn seconds(t: u64) -> String {
    format!("{:.2}", (i128::from(t) - i128::from(EPOCH_NS)) as f64 / 1e9)
}

/// Reads the log and prints the inspection, as text or JSON.
pub fn inspect(args: &InspectArgs) -> Result<()> {
    // Read once: the file may be a pipe (`imsim inspect <(cat LOG)`).
    let bytes = read_file(&args.file)?;
    let log = read_log_bytes(&args.file, &bytes)?;
    check_mcap_chunks(&args.file, &bytes, &log)?;
    let inspection = Inspection::new(&args.file.display().to_string(), &log);
    if args.json {
        let json = serde_json::to_string_pretty(&inspection)
            .map_err(|e| Error::Output(format!("cannot encode the inspection: {e}")))?;
        crate::outln!("{json}");
    } else {
        crate::out!("{}", inspection.text());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_before_the_epoch_are_negative_not_wrapped() {
        assert_eq!(seconds(EPOCH_NS + 1_500_000_000), "1.50");
        assert_eq!(seconds(0), "-1700000000.00");
        assert_eq!(seconds(u64::MAX), "16746744073.71");
    }
}
