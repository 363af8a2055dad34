//! MCAP logs (docs/model.md §8): schemas, exact read-back, determinism, `inspect`,
//! and clear errors on files that are not complete imsim logs.

use crate::common::{imsim, init, params_every, scratch};
use foxglove::Decode;
use foxglove::messages::{JointStates, Log, SceneUpdate};
use imsim::log::messages::trial_precision;
use imsim::log::{LogIdentity, LogLevel, LogSink, log_path, read_log, recording, sim_time};
use imsim::runner::batch::{Batch, History, RecordSink};
use imsim_systems::components::Model;
use imsim_systems::records::{EvalRecord, MoveRecord, TrialRecord};
use imsim_systems::spawn::{ReplicationInit, Role};
use imsim_systems::{Condition, Params};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Digest of the decoded messages of the golden log: tp replication 0 of
/// master seed 1, 300 trials, evaluations every 100, `--log steps
/// --log-every 50`. A change is a change of the log's content: make it only
/// on purpose, and regenerate it with
///     IMSIM_PRINT_GOLDEN=1 cargo test golden_log -- --nocapture
/// (Changed by issue 13 from 0xba4c307448b6ee17: the `/eval/trial` messages;
/// by issue 25 from 0x69c1c083c33225ca: `/arm/scene` rings and labels the
/// selected object, the arm is dark blue, unselected discs fainter, and a
/// scene at the run's start, at every level; by issue 25 from
/// 0x449604e28e21cc50: a scene at the run's end too, at every level, with
/// the arm's final posture and the last trial's object ringed, stamped at
/// the last evaluation, just before the run-end event; by issue 22 (keyed
/// evaluation streams change every `/eval` and `/eval/trial` message's
/// performances) from 0x72cb07dbb281bca7.)
const GOLDEN_LOG_DIGEST: u64 = 0x8f8e_c55f_8f25_8166;

/// Sends every record to two sinks.
struct Tee<'a>(&'a mut dyn RecordSink, &'a mut dyn RecordSink);

impl RecordSink for Tee<'_> {
    fn eval(&mut self, index: usize, record: &EvalRecord) {
        self.0.eval(index, record);
        self.1.eval(index, record);
    }
    fn trial(&mut self, index: usize, record: &TrialRecord) {
        self.0.trial(index, record);
        self.1.trial(index, record);
    }
    fn movement(&mut self, index: usize, record: &MoveRecord) {
        self.0.movement(index, record);
        self.1.movement(index, record);
    }
    fn end(&mut self, index: usize, posture: &MoveRecord) {
        self.0.end(index, posture);
        self.1.end(index, posture);
    }
}

fn identity(init: &ReplicationInit, k: u32) -> LogIdentity {
    let Role::Condition(condition, lr) = init.role else { unreachable!("tests log condition replications") };
    LogIdentity { condition, predictor_lr: lr, replication: k, seed: init.seed }
}

/// Runs `inits` (replication `ks[i]` of their cells) with a log sink at
/// `level` under `dir`; returns the records the batch produced and the paths.
fn run_logged(
    dir: &Path,
    params: &Params,
    inits: &[ReplicationInit],
    ks: &[u32],
    level: LogLevel,
    every: u64,
) -> (History, Vec<PathBuf>) {
    let ids = inits.iter().zip(ks).map(|(i, &k)| identity(i, k)).collect();
    let mut sink = LogSink::create(dir, params, level, every, ids).unwrap();
    let paths = sink.paths();
    let mut batch = Batch::new(Model::new(params), inits, recording(level, every));
    let mut history = History::new(batch.len());
    batch.run(&mut Tee(&mut history, &mut sink), &mut |_| {});
    sink.finish().unwrap();
    (history, paths)
}

/// Two replications of different conditions at level `steps`.
fn steps_run(name: &str) -> (Params, Vec<ReplicationInit>, History, Vec<PathBuf>) {
    let dir = scratch(name);
    let params = params_every(200);
    let inits = vec![init(0, Condition::SapTd, 0.05, 0, 600), init(1, Condition::Tp, 0.02, 3, 600)];
    let (history, paths) = run_logged(&dir, &params, &inits, &[0, 3], LogLevel::Steps, 50);
    (params, inits, history, paths)
}

/// Validates every message of the logs at `paths` against its channel's
/// schema (JSON schema, or protobuf descriptor and exact re-encoding);
/// returns the messages per topic.
fn validate_logs(paths: &[PathBuf]) -> BTreeMap<String, usize> {
    let mut checked: BTreeMap<String, usize> = BTreeMap::new();
    for path in paths {
        let bytes = std::fs::read(path).unwrap();
        let mut validators = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().expect("every channel has a schema");
            match (schema.encoding.as_str(), m.channel.message_encoding.as_str()) {
                ("jsonschema", "json") => {
                    let v = validators.entry(schema.id).or_insert_with(|| {
                        let s: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
                        jsonschema::validator_for(&s).unwrap()
                    });
                    let msg: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                    if let Err(e) = v.validate(&msg) {
                        panic!("{} message {} invalid: {e}", m.channel.topic, m.sequence);
                    }
                }
                ("protobuf", "protobuf") => {
                    // The schema is a FileDescriptorSet that defines the named message…
                    let set = <foxglove::prost_types::FileDescriptorSet as prost::Message>::decode(
                        &schema.data[..],
                    )
                    .unwrap();
                    let (package, name) = schema.name.split_once('.').unwrap();
                    assert!(
                        set.file.iter().any(
                            |f| f.package() == package && f.message_type.iter().any(|t| t.name() == name)
                        ),
                        "{} is not in its descriptor set",
                        schema.name
                    );
                    // …and the payload decodes as it, to the same bytes.
                    let reencoded = match schema.name.as_str() {
                        "foxglove.Log" => reencode(Log::decode(&m.data[..]).unwrap()),
                        "foxglove.JointStates" => reencode(JointStates::decode(&m.data[..]).unwrap()),
                        "foxglove.SceneUpdate" => reencode(SceneUpdate::decode(&m.data[..]).unwrap()),
                        other => panic!("unexpected schema {other}"),
                    };
                    assert_eq!(reencoded, m.data.as_ref(), "{} message {}", m.channel.topic, m.sequence);
                }
                other => panic!("unexpected encodings {other:?}"),
            }
            *checked.entry(m.channel.topic.clone()).or_default() += 1;
        }
    }
    checked
}

#[test]
fn every_message_validates_against_its_channels_schema() {
    let (_, _, _, paths) = steps_run("logs-schemas");
    let checked = validate_logs(&paths);
    let topics: Vec<&str> = checked.keys().map(String::as_str).collect();
    assert_eq!(topics, ["/arm/joints", "/arm/scene", "/eval", "/eval/trial", "/events", "/trial"]);
    assert_eq!(checked["/eval/trial"], checked["/eval"], "one /eval/trial message per evaluation");
    assert_eq!(checked["/trial"], 1200);
    // The validator is not vacuous: a message missing a required field fails.
    let schema: serde_json::Value = serde_json::from_str(imsim::log::messages::TRIAL_SCHEMA).unwrap();
    let bad = serde_json::json!({"trial": 1, "task": 0, "touched": true, "moves": 3, "prediction": 0.5});
    assert!(!jsonschema::is_valid(&schema, &bad));
}

/// A replication that faults on purpose (a critic rate so large that a
/// weight overflows and `inf - inf` makes a NaN, as `tests/golden.rs`'s
/// fault) logs non-finite values as the schemas say (`null`, in `/eval` and
/// `/trial`), and its NaN joint angles as the one NaN `f64::NAN`, whatever
/// bits the CPU or the lockstep form gave them.
#[test]
fn a_faulting_runs_logs_validate_and_write_one_nan() {
    let dir = scratch("logs-faulting");
    let mut params = params_every(50);
    params.expert.critic_lr = 1e300;
    let inits = vec![init(0, Condition::Tp, 0.05, 0, 3000)];
    let (_, paths) = run_logged(&dir, &params, &inits, &[0], LogLevel::Steps, 1);
    let checked = validate_logs(&paths);
    assert!(checked["/arm/joints"] > 0);
    let mut nan_joints = 0;
    for path in &paths {
        let bytes = std::fs::read(path).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap().map(Result::unwrap) {
            if m.channel.topic == "/arm/joints" {
                for j in JointStates::decode(&m.data[..]).unwrap().joints {
                    let x = j.position.unwrap();
                    if x.is_nan() {
                        assert_eq!(x.to_bits(), f64::NAN.to_bits(), "{}", j.name);
                        nan_joints += 1;
                    }
                }
            }
        }
    }
    assert!(nan_joints > 0, "a faulting arm's angles are NaN in the log");
}

fn reencode<T: foxglove::Encode>(msg: T) -> Vec<u8> {
    let mut buf = Vec::new();
    msg.encode(&mut buf).unwrap();
    buf
}

#[test]
fn reading_back_gives_exactly_the_records_the_run_produced() {
    let (params, inits, history, paths) = steps_run("logs-read-back");
    for (i, path) in paths.iter().enumerate() {
        let log = read_log(path).unwrap();
        assert_eq!(log.identity, identity(&inits[i], [0, 3][i]));
        assert_eq!(log.params, params);
        assert_eq!((log.level, log.log_every), (LogLevel::Steps, 50));
        assert_eq!(log.evals, history.evals[i], "/eval of replication {i}");
        // p and R_s are stored to six decimals; everything else exactly.
        let rounded: Vec<TrialRecord> = history.trials[i]
            .iter()
            .map(|r| TrialRecord {
                prediction: trial_precision(r.prediction),
                reinforcement: trial_precision(r.reinforcement),
                ..*r
            })
            .collect();
        assert_eq!(log.trials, rounded, "/trial of replication {i}");
        assert_eq!(log.trials.len(), 600);
        assert!(history.trials[i].iter().any(|r| r.prediction != trial_precision(r.prediction)));
        assert_eq!(log.evals.len(), 4, "trials 0, 200, 400, 600");

        let bytes = std::fs::read(path).unwrap();
        let (mut joints, mut scenes, mut events) = (Vec::new(), Vec::new(), Vec::new());
        let mut last = 0;
        let mut sequences: BTreeMap<String, Vec<u32>> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            assert!(m.log_time >= last && m.log_time >= sim_time(0), "time never goes back");
            assert_eq!(m.publish_time, m.log_time);
            last = m.log_time;
            sequences.entry(m.channel.topic.clone()).or_default().push(m.sequence);
            match m.channel.topic.as_str() {
                "/arm/joints" => joints.push((m.log_time, JointStates::decode(&m.data[..]).unwrap())),
                "/arm/scene" => scenes.push((m.log_time, SceneUpdate::decode(&m.data[..]).unwrap())),
                "/events" => events.push(Log::decode(&m.data[..]).unwrap().message),
                "/eval" => {
                    let e: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                    assert_eq!(m.log_time, sim_time(e["moves"].as_u64().unwrap()), "stamped at its move");
                }
                _ => {}
            }
        }
        // `/trial` leaves the sequence unset (0); every other channel counts from 1.
        for (topic, seq) in &sequences {
            let want: Vec<u32> =
                if topic == "/trial" { vec![0; seq.len()] } else { (1..=seq.len() as u32).collect() };
            assert_eq!(seq, &want, "sequence numbers of {topic}");
        }
        let moves = &history.moves[i];
        assert!(!moves.is_empty() && moves.iter().all(|m| m.trial % 50 == 0), "one trial in 50");
        // First the run-start scene: the objects, none selected.
        let (t0, start) = scenes.remove(0);
        assert_eq!(t0, sim_time(0));
        assert!(start.entities[1].cylinders.iter().all(|c| c.color.unwrap().a < 1.0), "none selected");
        // Last the run-end scene, at the last evaluation: the arm's final
        // posture (run lengths of 600 trials: the last trial is sampled),
        // the last trial's object selected.
        let (t1, end) = scenes.pop().unwrap();
        let last = moves.last().unwrap();
        assert_eq!((t1, last.trial), (sim_time(log.evals.last().unwrap().moves), 600));
        let p = &end.entities[0].lines[0].points;
        assert_eq!(
            [p[1].x, p[1].y, p[2].x, p[2].y],
            [last.elbow[0], last.elbow[1], last.hand[0], last.hand[1]]
        );
        assert_eq!(end.entities[1].cylinders[usize::from(last.task)].color.unwrap().a, 1.0);
        assert_eq!(end.entities[1].texts[0].text, format!("T{} selected", last.task));
        assert_eq!((joints.len(), scenes.len()), (moves.len(), moves.len()));
        for ((m, (tj, j)), (ts, s)) in moves.iter().zip(&joints).zip(&scenes) {
            assert_eq!((*tj, *ts), (sim_time(m.moves_total), sim_time(m.moves_total)));
            let angles: Vec<f64> = j.joints.iter().map(|j| j.position.unwrap()).collect();
            assert_eq!(angles, [m.angles[0].to_radians(), m.angles[1].to_radians()]);
            let p = &s.entities[0].lines[0].points;
            assert_eq!([p[1].x, p[1].y, p[2].x, p[2].y], [m.elbow[0], m.elbow[1], m.hand[0], m.hand[1]]);
            assert_eq!(s.entities[1].cylinders[usize::from(m.task)].color.unwrap().a, 1.0, "selected task");
        }
        assert!(
            events[0].starts_with("run start") && events.last().unwrap().starts_with("run end"),
            "{events:?}"
        );
    }
}

#[test]
fn summary_logs_hold_evaluations_events_and_the_run_start_and_end_scenes() {
    let dir = scratch("logs-summary");
    let params = params_every(100);
    let inits = [init(0, Condition::Sp, 0.05, 0, 300)];
    let (history, paths) = run_logged(&dir, &params, &inits, &[0], LogLevel::Summary, 1000);
    let log = read_log(&paths[0]).unwrap();
    let topics: Vec<&str> = log.channels.iter().map(|c| c.topic.as_str()).collect();
    assert_eq!(topics, ["/eval", "/eval/trial", "/events", "/arm/scene"]);
    // Two scenes, at the run's start and at its end (issue 25: the 3D panel
    // is never empty), the end one with the arm's final posture.
    let scene = log.channels.iter().find(|c| c.topic == "/arm/scene").unwrap();
    let end = imsim::log::sim_time(history.evals[0].last().unwrap().moves);
    assert_eq!(
        (scene.messages, scene.first_time, scene.last_time),
        (2, Some(imsim::log::EPOCH_NS), Some(end))
    );
    assert_eq!(log.evals, history.evals[0]);
    assert!(log.trials.is_empty() && history.trials[0].is_empty());
    assert_eq!(paths[0], log_path(&dir, &log.identity));
    assert_eq!(paths[0], dir.join("logs/sp/lr-0.05/rep-0.mcap"));
}

#[test]
fn golden_log_digest_is_unchanged_and_a_replication_logs_the_same_alone_or_in_a_batch() {
    let params = params_every(100);
    let alone = init(0, Condition::Tp, 0.05, 0, 300);
    let (_, solo) = run_logged(&scratch("logs-alone"), &params, &[alone], &[0], LogLevel::Steps, 50);
    let solo = read_log(&solo[0]).unwrap().digest;
    if std::env::var_os("IMSIM_PRINT_GOLDEN").is_some() {
        println!("const GOLDEN_LOG_DIGEST: u64 = 0x{solo:016x};");
    }
    assert_eq!(solo, GOLDEN_LOG_DIGEST, "log content changed: see GOLDEN_LOG_DIGEST");
    // The same replication at position 2 of a mixed batch.
    let mut inits: Vec<_> = [Condition::SapTd, Condition::Random, Condition::Tp, Condition::Sp]
        .iter()
        .enumerate()
        .map(|(i, &c)| init(i as u32, c, 0.05, 0, 300))
        .collect();
    inits[3].trials = 500;
    let (_, paths) = run_logged(&scratch("logs-batch"), &params, &inits, &[0; 4], LogLevel::Steps, 50);
    let digests: Vec<u64> = paths.iter().map(|p| read_log(p).unwrap().digest).collect();
    assert_eq!(digests[2], solo);
    assert_ne!(digests[0], digests[1], "different replications log different content");
}

#[test]
fn a_400k_trial_log_at_level_trials_stays_under_16_mb() {
    // The two conditions with the largest `/trial` logs (docs/logs.md).
    let dir = scratch("logs-size");
    let inits = [init(0, Condition::SpTd, 0.05, 0, 400_000), init(1, Condition::Sap, 0.05, 0, 400_000)];
    let (_, paths) = run_logged(&dir, &Params::default(), &inits, &[0, 0], LogLevel::Trials, 1000);
    for path in &paths {
        let size = std::fs::metadata(path).unwrap().len();
        assert!(size <= 16_000_000, "{}: {size} bytes", path.display());
    }
}

/// Runs the binary at `threads` on four groups' worth of replications,
/// logging at `steps`; returns every replication's log digest.
fn log_digests_at_threads(threads: u32) -> Vec<u64> {
    let dir = scratch(&format!("logs-threads-{threads}"));
    let reps = (4 * imsim::runner::batch::CHUNK).to_string();
    let t = threads.to_string();
    let d = dir.to_str().unwrap();
    let args = ["run", "--condition", "sap-td", "--replications", &reps, "--trials", "200"];
    let more =
        ["--set", "evaluation.every=100", "--log", "steps", "--log-every", "40", "--threads", &t, "--out", d];
    imsim(args).args(more).ok();
    (0..(4 * imsim::runner::batch::CHUNK))
        .map(|k| read_log(&dir.join(format!("logs/sap-td/lr-0.05/rep-{k}.mcap"))).unwrap().digest)
        .collect()
}

#[test]
fn logs_are_identical_at_one_two_and_four_threads() {
    let one = log_digests_at_threads(1);
    assert_eq!(one.len(), (4 * imsim::runner::batch::CHUNK));
    for threads in [2, 4] {
        assert_eq!(log_digests_at_threads(threads), one, "logs at {threads} threads");
    }
}

#[test]
fn inspect_agrees_with_run_on_trials_to_criterion() {
    let dir = scratch("logs-inspect");
    let d = dir.to_str().unwrap();
    // Two easy objects and an impossible one, so that some replications
    // reach the criterion within a short run and some do not.
    let config = dir.join("easy.toml");
    let object = |x: f64, y: f64, r: f64, class: &str| {
        format!("[[objects]]\nx = {x}\ny = {y}\nr = {r}\nclass = \"{class}\"\n")
    };
    let toml = [
        object(0.25, 0.65, 0.06, "easy"),
        object(0.65, 0.25, 0.06, "easy"),
        object(1.1, 0.35, 0.05, "impossible"),
    ];
    std::fs::write(&config, toml.concat()).unwrap();
    imsim(["run", "--replications", "8", "--trials", "3000", "--config", config.to_str().unwrap()])
        .args(["--set", "evaluation.every=100", "--set", "evaluation.criterion=0.8", "--out", d])
        .ok();
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("results.json")).unwrap()).unwrap();
    let reps = results["replications"].as_array().unwrap();
    // The instruction set that ran is recorded in results.json (outside
    // every digest; not in the logs, whose bytes must not depend on the machine).
    let isa = results["isa"].as_str().unwrap();
    assert!(isa.parse::<imsim_systems::simd::Isa>().is_ok_and(|i| i.available()), "isa {isa}");
    let mut reached = 0;
    for r in reps {
        let k = r["replication"].as_u64().unwrap();
        let file = dir.join(format!("logs/tp/lr-0.05/rep-{k}.mcap"));
        let got: serde_json::Value =
            serde_json::from_str(&imsim(["inspect", "--json", file.to_str().unwrap()]).stdout()).unwrap();
        assert_eq!(got["trials_to_criterion"], r["trials_to_criterion"], "replication {k}");
        assert_eq!(got["final_performance"], r["final_performance"], "replication {k}");
        assert_eq!(got["identity"]["seed"], r["seed"]);
        assert_eq!(got["moves"], r["moves"]);
        reached += usize::from(!r["trials_to_criterion"].is_null());
    }
    assert!(reached > 0 && reached < reps.len(), "a mix of reached ({reached}) and not reached");
    let text = imsim(["inspect", dir.join("logs/tp/lr-0.05/rep-0.mcap").to_str().unwrap()]).stdout();
    let seed = reps[0]["seed"].to_string();
    for want in ["/eval", "imsim.Evaluation", "/events", "foxglove.Log", "trials to 95%", &seed] {
        assert!(text.contains(want), "{want:?} missing from:\n{text}");
    }
}

/// Writes a valid MCAP file with channels imsim does not write.
fn foreign_mcap(path: &Path) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new().library("someone-else/1.0").create(file).unwrap();
    let sid = w.add_schema("other.Pose", "jsonschema", br#"{"type":"object"}"#).unwrap();
    let ch = w.add_channel(sid, "/robot/pose", "json", &BTreeMap::new()).unwrap();
    for i in 0..10u32 {
        let t = 1_000_000_000 + u64::from(i);
        let header =
            mcap::records::MessageHeader { channel_id: ch, sequence: i, log_time: t, publish_time: t };
        w.write_to_known_channel(&header, br#"{"x":1}"#).unwrap();
    }
    w.finish().unwrap();
}

fn read_error(path: &Path) -> String {
    let e = read_log(path).unwrap_err();
    assert!(matches!(e, imsim::error::Error::Input(_)), "{e:?}");
    let text = e.to_string();
    assert!(!text.contains('\n'), "one line: {text}");
    text
}

#[test]
fn bad_files_get_a_clear_one_line_error() {
    let dir = scratch("logs-bad");
    let params = params_every(100);
    let (_, paths) =
        run_logged(&dir, &params, &[init(0, Condition::Tp, 0.05, 0, 300)], &[0], LogLevel::Trials, 1000);
    let good = std::fs::read(&paths[0]).unwrap();
    let total = read_log(&paths[0]).unwrap().messages;
    let bad = dir.join("bad.mcap");
    for cut in [3, 8, 40, good.len() / 3, good.len() / 2, good.len() - 100, good.len() - 1] {
        std::fs::write(&bad, &good[..cut]).unwrap();
        let e = read_error(&bad);
        assert!(e.contains("truncated") && e.contains("mcap recover"), "cut at {cut}: {e}");
        assert!(e.contains("messages could be read"), "cut at {cut}: {e}");
    }
    // Cut inside the summary: every message is still in the data section.
    std::fs::write(&bad, &good[..good.len() - 100]).unwrap();
    assert!(read_error(&bad).contains(&format!(": {total} messages could be read")), "{}", read_error(&bad));

    std::fs::write(&bad, b"").unwrap();
    assert!(read_error(&bad).contains("empty file"));
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    let noise: Vec<u8> = (0..4096)
        .map(|_| {
            x = imsim_systems::model::random::splitmix64(x);
            x as u8
        })
        .collect();
    std::fs::write(&bad, &noise).unwrap();
    assert!(read_error(&bad).contains("not an MCAP file"));
    // The magic, then noise: damaged, not a panic.
    std::fs::write(&bad, [mcap::MAGIC, &noise[..]].concat()).unwrap();
    assert!(read_error(&bad).contains("truncated or damaged"));

    let foreign = dir.join("foreign.mcap");
    foreign_mcap(&foreign);
    let e = read_error(&foreign);
    assert!(e.contains("not written by imsim") && e.contains("/robot/pose"), "{e}");
    assert!(read_error(&dir.join("missing.mcap")).contains("missing.mcap: missing"));

    // Through the binary: exit code 2 and one line on stderr.
    imsim(["inspect", foreign.to_str().unwrap()]).refused(2, "not written by imsim");
}

#[test]
fn the_foxglove_layout_plots_fields_the_logs_have() {
    let layout: serde_json::Value =
        serde_json::from_str(include_str!("../schemas/foxglove-layout.json")).unwrap();
    let schema: serde_json::Value = serde_json::from_str(imsim::log::messages::EVALUATION_SCHEMA).unwrap();
    let x_schema: serde_json::Value =
        serde_json::from_str(imsim::log::messages::EVALUATION_TRIAL_SCHEMA).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let mut plotted = Vec::new();
    for (id, config) in panels {
        // Lichtblick reads one title key, Foxglove the other (issue 13).
        let title =
            config["lichtblickPanelTitle"].as_str().unwrap_or_else(|| panic!("{id}: no Lichtblick title"));
        assert_eq!(config["foxglovePanelTitle"], title, "{id}: the same title for Foxglove");
        if id.starts_with("Plot!") {
            // Training trials from /eval/trial: Lichtblick 1.28 draws nothing when the
            // x axis is a path on the same topic as the series (issue 13).
            assert_eq!(config["xAxisVal"], "custom", "{id}");
            assert_eq!(config["xAxisPath"]["value"], "/eval/trial.trial", "{id}");
            assert!(x_schema["properties"].get("trial").is_some());
            for path in config["paths"].as_array().unwrap().iter().map(|p| p["value"].as_str().unwrap()) {
                let field = path.strip_prefix("/eval.").unwrap_or_else(|| panic!("{path} is not on /eval"));
                let name = field.split('[').next().unwrap();
                assert!(
                    schema["properties"].get(name).is_some(),
                    "{path}: no field {name} in imsim.Evaluation"
                );
                plotted.push(field.to_string());
            }
        }
    }
    for t in 0..4 {
        assert!(plotted.contains(&format!("performance[{t}]")), "learnable task {t}'s performance");
    }
    assert!(plotted.iter().filter(|f| f.starts_with("probability[")).count() == 8);
    // Readable at a glance (issue 25): legends beside the data, not over it;
    // a task at 0 or 1 off the frame's edge; coinciding probabilities drawn
    // thin over thick so each shows; a grid that is not the arm's colour.
    for id in ["Plot!performance", "Plot!probability"] {
        assert_eq!(panels[id]["legendDisplay"], "left", "{id}");
        assert!(
            panels[id]["minYValue"].as_f64().unwrap() < 0.0
                && panels[id]["maxYValue"].as_f64().unwrap() > 1.0
        );
    }
    let widths: Vec<f64> = panels["Plot!probability"]["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["lineSize"].as_f64().unwrap())
        .collect();
    // Lichtblick draws the first series on top: within a class the later
    // ones widen under it; the impossible tasks stay thin (issue 37: they
    // drew a heavy band), each class in its own hue (`report::colours::CLASS_SHADES`).
    assert!(widths[0] < widths[1] && widths[2] < widths[3], "easy, difficult thin to thick: {widths:?}");
    assert!(widths[4..].windows(2).all(|w| w[0] < w[1]), "tasks 4-7 thin to thick: {widths:?}");
    assert!(widths[4..].iter().all(|&w| w <= 2.5), "the impossible tasks thin: {widths:?}");
    assert_ne!(panels["3D!arm"]["layers"]["grid"]["color"], "#248eff", "not the default blue");
    assert_eq!(panels["3D!arm"]["topics"]["/arm/scene"]["visible"], true);
    // No frame named: Lichtblick draws in the only one the scenes use
    // (`FRAME`); a named frame (or a grid in it) logs "Frame world not found"
    // until the first scene, a red "Show logs" dot (issue 37).
    assert!(panels["3D!arm"].get("followTf").is_none());
    assert!(panels["3D!arm"]["layers"]["grid"].get("frameId").is_none());
    // Every panel id in the layout tree has a config.
    let ids = crate::common::layout_panel_ids(&layout);
    assert_eq!(ids, panels.keys().cloned().collect::<Vec<_>>());
}
