//! What one replication's evaluations become on the wire, the one path
//! both the log writer (`super::writer`) and the live view
//! (`crate::live::view`) take: each evaluation record is an `/eval`
//! message, its `/eval/trial` message, and, the first time an evaluation
//! meets the criterion, a criterion event on `/events`
//! ([`EvalTrack::messages`]); the run ends with a run-end event
//! ([`EvalTrack::end`]). Where the messages go, and at what time, is the
//! caller's (a log stamps them with simulated time, the live view events
//! with the wall clock).

use super::foxglove::{criterion_text, run_end_text};
use super::meets_criterion;
use super::messages::{Evaluation, EvaluationTrial};
use imsim_systems::Params;
use imsim_systems::records::EvalRecord;

/// What a replication's evaluations carry from one to the next (and what a
/// checkpoint keeps of them for its log).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EvalTrack {
    /// The latest evaluation.
    pub last: Option<EvalRecord>,
    /// The training trials at the first evaluation that met the criterion.
    pub criterion: Option<u64>,
}

/// The messages of one evaluation, in the order they go out.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalMessages {
    /// `/eval`.
    pub eval: Evaluation,
    /// `/eval/trial`, with the sequence number of its `/eval` message.
    pub eval_trial: EvaluationTrial,
    /// The criterion event (`/events`), the first time an evaluation meets it.
    pub criterion: Option<String>,
}

impl EvalTrack {
    /// The messages of evaluation `r` of a run under `params`; `r` becomes
    /// the latest.
    pub fn messages(&mut self, params: &Params, r: &EvalRecord) -> EvalMessages {
        self.last = Some(*r);
        let criterion = (self.criterion.is_none() && meets_criterion(params, r)).then(|| {
            self.criterion = Some(r.trial);
            criterion_text(r)
        });
        EvalMessages { eval: Evaluation::from(r), eval_trial: EvaluationTrial { trial: r.trial }, criterion }
    }

    /// The run-end event's text, after the evaluations so far.
    pub fn end(&self) -> String {
        run_end_text(self.last.as_ref(), self.criterion)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imsim_systems::model::MAX_TASKS;

    #[test]
    fn the_criterion_event_comes_once_and_the_end_names_it() {
        let params = Params::default();
        let mut track = EvalTrack::default();
        assert_eq!(track.end(), "run end: no evaluation");
        let zero = [0.0; MAX_TASKS];
        let mut r = EvalRecord {
            trial: 100,
            moves: 4000,
            n_tasks: params.objects.len() as u8,
            performance: zero,
            probability: zero,
            k: zero,
            share: zero,
            predictor: zero,
        };
        let below = track.messages(&params, &r);
        assert_eq!((below.eval_trial.trial, below.criterion), (100, None));
        assert_eq!(below.eval, Evaluation::from(&r));
        r.performance = [1.0; MAX_TASKS];
        r.trial = 200;
        let met = track.messages(&params, &r);
        assert!(met.criterion.as_deref().is_some_and(|t| t.starts_with("criterion reached at trial 200")));
        r.trial = 300;
        assert_eq!(track.messages(&params, &r).criterion, None, "once");
        assert_eq!(track, EvalTrack { last: Some(r), criterion: Some(200) });
        assert!(track.end().ends_with("trials to criterion 200"), "{}", track.end());
    }
}
