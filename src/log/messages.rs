//! imsim's own channels: serde mirrors of the model's records, sent as JSON
//! with a JSON schema (schema encoding `jsonschema`, message encoding `json`).
//! The schemas live in `schemas/` and are compiled in.

use crate::error::{Error, Result};
use imsim_systems::model::MAX_TASKS;
use imsim_systems::records::{EvalRecord, TrialRecord};
use serde::{Deserialize, Serialize};

/// The `/eval` topic.
pub const EVAL_TOPIC: &str = "/eval";
/// The `/eval/trial` topic: the training trials of each `/eval` message.
pub const EVAL_TRIAL_TOPIC: &str = "/eval/trial";
/// The `/trial` topic.
pub const TRIAL_TOPIC: &str = "/trial";
/// Schema name of `/eval`.
pub const EVALUATION_SCHEMA_NAME: &str = "imsim.Evaluation";
/// Schema name of `/eval/trial`.
pub const EVALUATION_TRIAL_SCHEMA_NAME: &str = "imsim.EvaluationTrial";
/// Schema name of `/trial`.
pub const TRIAL_SCHEMA_NAME: &str = "imsim.Trial";
/// The JSON schema of `/eval` (`schemas/imsim.Evaluation.json`).
pub const EVALUATION_SCHEMA: &str = include_str!("../../schemas/imsim.Evaluation.json");
/// The JSON schema of `/eval/trial` (`schemas/imsim.EvaluationTrial.json`).
pub const EVALUATION_TRIAL_SCHEMA: &str = include_str!("../../schemas/imsim.EvaluationTrial.json");
/// The JSON schema of `/trial` (`schemas/imsim.Trial.json`).
pub const TRIAL_SCHEMA: &str = include_str!("../../schemas/imsim.Trial.json");

/// Decimal places of the two floats of a `/trial` message (p and R_s).
pub const TRIAL_DECIMALS: u32 = 6;

/// `x` as a `/trial` message stores it: rounded to [`TRIAL_DECIMALS`]
/// decimal places (the nearest `f64` to `round(x · 10⁶) / 10⁶`, so an
/// absolute error of at most 5·10⁻⁷), with −0 written as 0. JSON writes it as
/// the shortest decimal that reads back to it (`0.715328`), and applying it
/// again changes nothing.
///
/// p and R_s are of order 1 (p predicts a touch, R_s is in [0, 1]), so six
/// decimals are far below anything a plot or a per-trial analysis resolves;
/// the selector state they feed is in `/eval` at full precision. Written
/// exactly, the two would be a third of a 400,000-trial log (docs/logs.md).
pub fn trial_precision(x: f64) -> f64 {
    const SCALE: f64 = 10u64.pow(TRIAL_DECIMALS) as f64;
    (x * SCALE).round() / SCALE + 0.0
}

/// JSON has no NaN or infinity: serde_json writes a non-finite `f64` as
/// `null` (a replication that stopped on a fault logs its non-finite
/// predictor or selector values so), and these read `null` back as NaN, so
/// every log imsim wrote decodes.
mod non_finite {
    use serde::{Deserialize, Deserializer};

    /// A number, or `null` as NaN.
    pub fn one<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Option::<f64>::deserialize(d).map(|x| x.unwrap_or(f64::NAN))
    }

    /// An array of numbers, each `null` as NaN.
    pub fn many<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Option<f64>>::deserialize(d).map(|v| v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
    }
}

/// One `/eval` message: an [`EvalRecord`] with its arrays cut to `n_tasks`
/// (a non-finite value is `null`, read back as NaN).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Evaluation {
    /// Training trials done when it was taken.
    pub trial: u64,
    /// Training moves done when it was taken.
    pub moves: u64,
    /// Performance per task.
    #[serde(deserialize_with = "non_finite::many")]
    pub performance: Vec<f64>,
    /// Selection probability per task.
    #[serde(deserialize_with = "non_finite::many")]
    pub probability: Vec<f64>,
    /// Selector units K per task.
    #[serde(deserialize_with = "non_finite::many")]
    pub k: Vec<f64>,
    /// Share of the last window's trials per task.
    #[serde(deserialize_with = "non_finite::many")]
    pub share: Vec<f64>,
    /// Predictor state per task.
    #[serde(deserialize_with = "non_finite::many")]
    pub predictor: Vec<f64>,
}

impl From<&EvalRecord> for Evaluation {
    fn from(r: &EvalRecord) -> Self {
        let n = usize::from(r.n_tasks).min(MAX_TASKS);
        Self {
            trial: r.trial,
            moves: r.moves,
            performance: r.performance[..n].to_vec(),
            probability: r.probability[..n].to_vec(),
            k: r.k[..n].to_vec(),
            share: r.share[..n].to_vec(),
            predictor: r.predictor[..n].to_vec(),
        }
    }
}

impl Evaluation {
    /// The record back, or a one-line error when the arrays are not all of
    /// one length between 1 and [`MAX_TASKS`].
    pub fn to_record(&self) -> Result<EvalRecord> {
        let n = self.performance.len();
        let arrays = [&self.probability, &self.k, &self.share, &self.predictor];
        if n == 0 || n > MAX_TASKS || arrays.iter().any(|a| a.len() != n) {
            return Err(Error::Input(format!(
                "evaluation at trial {} has arrays of lengths {n}, {}, {}, {}, {} (expected one length from 1 to {MAX_TASKS})",
                self.trial,
                self.probability.len(),
                self.k.len(),
                self.share.len(),
                self.predictor.len()
            )));
        }
        let fill = |v: &[f64]| {
            let mut a = [0.0; MAX_TASKS];
            a[..n].copy_from_slice(v);
            a
        };
        Ok(EvalRecord {
            trial: self.trial,
            moves: self.moves,
            n_tasks: n as u8,
            performance: fill(&self.performance),
            probability: fill(&self.probability),
            k: fill(&self.k),
            share: fill(&self.share),
            predictor: fill(&self.predictor),
        })
    }
}

/// One `/eval/trial` message: the `trial` of the `/eval` message written
/// just before it, at the same time and with the same sequence number.
///
/// It exists for viewers: a Plot whose x axis is a message path on the same
/// topic as its series draws nothing in Lichtblick 1.28 (its plot data
/// builder drops the series of the x axis's topic), so the layout's Figures
/// 4–5 take their x axis, training trials, from this topic (docs/logs.md,
/// "Opening a run in Foxglove").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationTrial {
    /// Training trials done when the evaluation was taken.
    pub trial: u64,
}

/// One `/trial` message: a [`TrialRecord`] without its clock, which is the
/// message's `log_time` (see [`Trial::to_record`]), and with p and R_s
/// rounded by [`trial_precision`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trial {
    /// 1-based index of the trial.
    pub trial: u64,
    /// Selected task.
    pub task: u8,
    /// Whether it ended in a successful touch.
    pub touched: bool,
    /// Moves it took.
    pub moves: u32,
    /// The prediction p used in R_s, to [`TRIAL_DECIMALS`] decimals
    /// (`null`, read as NaN, when not finite).
    #[serde(deserialize_with = "non_finite::one")]
    pub prediction: f64,
    /// The intrinsic reinforcement R_s, to [`TRIAL_DECIMALS`] decimals
    /// (`null`, read as NaN, when not finite).
    #[serde(deserialize_with = "non_finite::one")]
    pub reinforcement: f64,
}

impl From<&TrialRecord> for Trial {
    fn from(r: &TrialRecord) -> Self {
        Self {
            trial: r.trial,
            task: r.task,
            touched: r.touched,
            moves: r.moves,
            prediction: trial_precision(r.prediction),
            reinforcement: trial_precision(r.reinforcement),
        }
    }
}

impl Trial {
    /// The record back, given the training moves done at its end (the
    /// message's `log_time` as [`moves_at`](super::moves_at) reads it), with
    /// p and R_s as the message stores them (see [`trial_precision`]).
    pub fn to_record(&self, moves_total: u64) -> TrialRecord {
        let t = self;
        TrialRecord {
            trial: t.trial,
            moves_total,
            task: t.task,
            touched: t.touched,
            moves: t.moves,
            prediction: t.prediction,
            reinforcement: t.reinforcement,
        }
    }
}

#[cfg(test)]
mod non_finite_tests {
    use super::*;

    /// Every `type` in imsim's schemas is one type name: Lichtblick 1.28
    /// refuses a channel whose JSON schema has a type union (it alerts
    /// "Unsupported type [\"number\",\"null\"]" and plots nothing), so a
    /// non-finite value's `null` stays outside the schemas (see their
    /// descriptions) rather than in them.
    #[test]
    fn schema_types_are_single_names_as_lichtblick_parses() {
        fn check(v: &serde_json::Value, schema: &str) {
            match v {
                serde_json::Value::Object(m) => {
                    if let Some(t) = m.get("type") {
                        assert!(t.is_string(), "{schema}: type {t} is not one name");
                    }
                    m.values().for_each(|x| check(x, schema));
                }
                serde_json::Value::Array(a) => a.iter().for_each(|x| check(x, schema)),
                _ => {}
            }
        }
        for schema in
            [EVALUATION_SCHEMA, EVALUATION_TRIAL_SCHEMA, TRIAL_SCHEMA, crate::live::board::CELLS_SCHEMA]
        {
            check(&serde_json::from_str(schema).unwrap(), schema);
        }
    }

    /// A faulted replication's NaN and infinities are written as `null`
    /// and read back as NaN, in both message types; numbers stay numbers.
    #[test]
    fn non_finite_values_round_trip_as_null_and_nan() {
        let e = Evaluation {
            trial: 5,
            moves: 9,
            performance: vec![0.5, 1.0],
            probability: vec![0.5, 0.5],
            k: vec![f64::INFINITY, -1.0],
            share: vec![0.5, 0.5],
            predictor: vec![f64::NAN, 0.25],
        };
        let json = serde_json::to_string(&e).unwrap();
        assert!(json.contains(r#""k":[null,-1.0]"#) && json.contains(r#""predictor":[null,0.25]"#), "{json}");
        let back: Evaluation = serde_json::from_str(&json).unwrap();
        assert!(back.k[0].is_nan() && back.predictor[0].is_nan());
        assert_eq!((back.k[1], back.predictor[1], &back.performance), (-1.0, 0.25, &e.performance));
        let t =
            Trial { trial: 1, task: 2, touched: true, moves: 3, prediction: f64::NAN, reinforcement: 0.5 };
        let t_json = serde_json::to_string(&t).unwrap();
        assert!(t_json.contains(r#""prediction":null"#), "{t_json}");
        let back: Trial = serde_json::from_str(&t_json).unwrap();
        assert!(back.prediction.is_nan());
        assert_eq!(back.reinforcement, 0.5);
        assert!(
            serde_json::from_str::<Trial>(
                r#"{"trial":1,"task":2,"touched":true,"moves":3,"prediction":"x","reinforcement":0}"#
            )
            .is_err()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;
    use std::collections::BTreeSet;

    /// The schema's property names and its required names.
    fn schema_fields(schema: &str) -> (BTreeSet<String>, BTreeSet<String>) {
        let s: Value = serde_json::from_str(schema).expect("schema is JSON");
        assert_eq!(s["type"], "object");
        assert_eq!(s["additionalProperties"], false, "unknown fields must fail validation");
        let props = s["properties"].as_object().expect("properties").keys().cloned().collect();
        let required = s["required"]
            .as_array()
            .expect("required")
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        (props, required)
    }

    fn serialised_fields<T: Serialize>(msg: &T) -> BTreeSet<String> {
        serde_json::to_value(msg).unwrap().as_object().unwrap().keys().cloned().collect()
    }

    fn eval_record() -> EvalRecord {
        let mut r = EvalRecord {
            trial: 3000,
            moves: 41_234,
            n_tasks: 8,
            performance: [0.0; MAX_TASKS],
            probability: [0.125; MAX_TASKS],
            k: [0.0; MAX_TASKS],
            share: [0.125; MAX_TASKS],
            predictor: [0.0; MAX_TASKS],
        };
        r.performance[1] = 0.95;
        r.k[3] = -0.25;
        r.predictor[0] = 0.5;
        r
    }

    #[test]
    fn the_serde_types_and_the_schema_files_agree() {
        let eval = Evaluation::from(&eval_record());
        let trial = Trial::from(&TrialRecord {
            trial: 12,
            moves_total: 99,
            task: 2,
            touched: true,
            moves: 7,
            prediction: 0.25,
            reinforcement: 0.75,
        });
        let at = EvaluationTrial { trial: eval.trial };
        for (schema, fields) in [
            (EVALUATION_SCHEMA, serialised_fields(&eval)),
            (EVALUATION_TRIAL_SCHEMA, serialised_fields(&at)),
            (TRIAL_SCHEMA, serialised_fields(&trial)),
        ] {
            let (props, required) = schema_fields(schema);
            assert!(fields.is_subset(&props), "serialised {fields:?} beyond the schema's {props:?}");
            assert!(required.is_subset(&fields), "required {required:?} not all serialised in {fields:?}");
            assert_eq!(required, props, "every field is required, as Foxglove's own schemas do");
        }
        let title =
            |s: &str| serde_json::from_str::<Value>(s).unwrap()["title"].as_str().unwrap().to_string();
        assert_eq!(title(EVALUATION_SCHEMA), EVALUATION_SCHEMA_NAME);
        assert_eq!(title(EVALUATION_TRIAL_SCHEMA), EVALUATION_TRIAL_SCHEMA_NAME);
        assert_eq!(title(TRIAL_SCHEMA), TRIAL_SCHEMA_NAME);
    }

    #[test]
    fn records_round_trip_through_json() {
        let mut r = eval_record();
        r.n_tasks = 5;
        for a in [&mut r.performance, &mut r.probability, &mut r.k, &mut r.share, &mut r.predictor] {
            a[5..].fill(0.0);
        }
        let json = serde_json::to_string(&Evaluation::from(&r)).unwrap();
        assert!(json.contains("\"performance\":[0.0,0.95,0.0,0.0,0.0]"), "{json}");
        let back: Evaluation = serde_json::from_str(&json).unwrap();
        assert_eq!(back.to_record().unwrap(), r);
    }

    #[test]
    fn trials_store_p_and_r_s_to_six_decimals() {
        let r = TrialRecord {
            trial: 200_001,
            moves_total: 2_696_520,
            task: 1,
            touched: true,
            moves: 2,
            prediction: 0.7153278737740517,
            reinforcement: 0.2846721262259483,
        };
        let json = serde_json::to_string(&Trial::from(&r)).unwrap();
        assert_eq!(
            json,
            r#"{"trial":200001,"task":1,"touched":true,"moves":2,"prediction":0.715328,"reinforcement":0.284672}"#
        );
        let back: Trial = serde_json::from_str(&json).unwrap();
        let want = TrialRecord { prediction: 0.715328, reinforcement: 0.284672, ..r };
        assert_eq!(back.to_record(r.moves_total), want);
        // Tiny and negative-zero values are written as 0, halves round away from 0.
        for (x, stored) in [(1.1102230246251565e-15, 0.0), (-1e-9, 0.0), (0.9999999999999989, 1.0)] {
            assert_eq!(trial_precision(x).to_bits(), f64::to_bits(stored), "{x}");
        }
        assert_eq!(trial_precision(0.0000015), 0.000002);
        assert_eq!(trial_precision(0.1234567891), 0.123457);
        assert_eq!(serde_json::to_string(&trial_precision(1.0 / 3.0)).unwrap(), "0.333333");
        // Rounding what was read back changes nothing.
        let mut x = 0x2545_F491_4F6C_DD1Du64;
        for _ in 0..10_000 {
            x = imsim_systems::model::random::splitmix64(x);
            let v = (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 0.5;
            let once = trial_precision(v);
            let read: f64 = serde_json::from_str(&serde_json::to_string(&once).unwrap()).unwrap();
            assert_eq!(read.to_bits(), once.to_bits(), "{v}");
            assert_eq!(trial_precision(read).to_bits(), once.to_bits(), "{v}");
            assert!((once - v).abs() <= 5.000001e-7, "{v} -> {once}");
        }
    }

    #[test]
    fn ragged_evaluations_are_refused_in_one_line() {
        let mut e = Evaluation::from(&eval_record());
        e.k.pop();
        let err = e.to_record().unwrap_err().to_string();
        assert!(err.contains("lengths 8, 8, 7, 8, 8") && !err.contains('\n'), "{err}");
    }
}
