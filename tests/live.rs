//! The live view (issue 25): `run --live` and `experiment --live` serve the
//! log's channels over the Foxglove WebSocket protocol while the batch
//! runs, and change no file. A small client of the protocol (the handshake
//! Lichtblick makes, subprotocol `foxglove.sdk.v1`) subscribes to every
//! channel, which makes the shown replication's chunk collect move and
//! trial records its log does not ask for; every file of the run is then
//! compared, byte for byte, with the same run without `--live`.

use crate::common::{Imsim, assert_same_files, column, every_file, experiment_file, imsim, scratch};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// [`assert_same_files`] with the run's logs among the files compared.
fn assert_same_run(reference: &Path, got: &Path) {
    assert!(
        every_file(reference).iter().any(|(p, _)| p.extension().is_some_and(|e| e == "mcap")),
        "logs compared"
    );
    assert_same_files(reference, got, "with --live");
}

/// What a client of the live view received, by topic.
#[derive(Debug, Default)]
struct Received {
    /// Messages per topic.
    count: BTreeMap<String, usize>,
    /// The payloads of `/eval` and `/experiment/cells`, in order.
    json: BTreeMap<String, Vec<serde_json::Value>>,
    /// When each `/arm/scene` message was published (its frame's log time).
    scenes: Vec<Duration>,
    /// The schema names advertised, by topic.
    schemas: BTreeMap<String, String>,
}

/// Connects to the live view on `port` as Lichtblick does, subscribes to
/// every channel and reads until the server closes the connection.
fn watch(port: u16) -> Received {
    let stream = TcpStream::connect(("127.0.0.1", port)).expect("connect to the live view");
    stream.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let mut request = format!("ws://127.0.0.1:{port}").into_client_request().unwrap();
    request.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut socket, response): (WebSocket<TcpStream>, _) =
        tungstenite::client(request, stream).expect("the handshake Lichtblick makes");
    assert_eq!(response.headers()["Sec-WebSocket-Protocol"], "foxglove.sdk.v1");
    let mut topics = BTreeMap::new();
    let mut got = Received::default();
    loop {
        let message = match socket.read() {
            Ok(m) => m,
            // The run ended: the server closed every connection.
            Err(_) => break,
        };
        match message {
            Message::Text(text) => {
                let op: serde_json::Value = serde_json::from_str(&text).unwrap();
                if op["op"] == "advertise" {
                    let mut subscriptions = Vec::new();
                    for c in op["channels"].as_array().unwrap() {
                        let (id, topic) =
                            (c["id"].as_u64().unwrap(), c["topic"].as_str().unwrap().to_string());
                        got.schemas.insert(topic.clone(), c["schemaName"].as_str().unwrap().to_string());
                        topics.insert(id, topic);
                        subscriptions.push(serde_json::json!({ "id": id, "channelId": id }));
                    }
                    let subscribe = serde_json::json!({ "op": "subscribe", "subscriptions": subscriptions });
                    socket.send(Message::Text(subscribe.to_string().into())).unwrap();
                }
            }
            Message::Binary(data) => {
                // Opcode 1 (message data), subscription id, log time, payload.
                assert_eq!(data[0], 1, "a message-data frame");
                let id = u32::from_le_bytes(data[1..5].try_into().unwrap());
                let topic = topics[&u64::from(id)].clone();
                let payload = &data[13..];
                if topic == "/eval" || topic == "/experiment/cells" {
                    got.json.entry(topic.clone()).or_default().push(serde_json::from_slice(payload).unwrap());
                }
                if topic == "/arm/scene" {
                    // The frame's log time (the server's wall clock when it
                    // published), not the arrival: under load a socket
                    // delivers messages in bunches.
                    got.scenes
                        .push(Duration::from_nanos(u64::from_le_bytes(data[5..13].try_into().unwrap())));
                }
                *got.count.entry(topic).or_default() += 1;
            }
            Message::Close(_) => break,
            _ => {}
        }
    }
    got
}

/// Starts `run` (whose arguments hold `--live 127.0.0.1:0`), watches it
/// with [`watch`] from the line that names its port, and returns what came.
fn run_watched(run: Imsim) -> Received {
    run_watched_after(run, Duration::ZERO)
}

/// [`run_watched`], the client connecting `late` after the port is named.
fn run_watched_after(run: Imsim, late: Duration) -> Received {
    let mut command = run.command();
    let args = format!("{command:?}");
    let mut child = command.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let line = lines.next().expect("a line naming the port").unwrap();
    let port: u16 = line
        .split("ws://127.0.0.1:")
        .nth(1)
        .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no port in {line:?}"));
    std::thread::sleep(late);
    let got = watch(port);
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let status = child.wait().unwrap();
    assert!(status.success(), "{args}: {status}: {}", rest.join("\n"));
    got
}

#[test]
fn issue_25_a_watched_run_writes_the_files_of_an_unwatched_one() {
    let dir = scratch("issue-25-live-run");
    let (plain, live) = (dir.join("plain"), dir.join("live"));
    let run = |out: &Path| {
        imsim("run --condition tp --replications 4 --trials 3000 --group-size 2 --threads 2".split(' '))
            .args(["--log", "steps", "--log-every", "100", "--force", "--out", out.to_str().unwrap()])
    };
    run(&plain).ok();
    // Replication 1, paced at 800 × real time (16,000 moves a second): its
    // group runs for a few seconds, the other one at full speed.
    let got = run_watched(run(&live).args([
        "--live",
        "127.0.0.1:0",
        "--live-replication",
        "1",
        "--live-pace",
        "800",
    ]));
    assert_same_run(&plain, &live);
    let schemas = got.schemas.iter().map(|(t, s)| format!("{t} {s}")).collect::<Vec<_>>();
    assert_eq!(
        schemas,
        [
            "/arm/joints foxglove.JointStates",
            "/arm/scene foxglove.SceneUpdate",
            "/eval imsim.Evaluation",
            "/eval/trial imsim.EvaluationTrial",
            "/events foxglove.Log",
            "/experiment/cells imsim.ExperimentCells",
            "/trial imsim.Trial",
        ],
        "the log's channels, and the table of the run's one cell (issue 37: the layout's Table panel waited red)"
    );
    let last = got.json["/experiment/cells"].last().expect("a run's cells messages");
    let cell = &last["cells"][0];
    assert_eq!((cell["condition"].as_str(), cell["done"].as_u64()), (Some("tp"), Some(4)), "{last}");
    for topic in ["/arm/joints", "/arm/scene", "/eval", "/eval/trial", "/trial", "/events"] {
        assert!(got.count.get(topic).is_some_and(|&n| n > 0), "{topic}: {:?}", got.count);
    }
    // /eval: the shown replication's evaluations, rising, up to its end.
    let trials: Vec<u64> = got.json["/eval"].iter().map(|e| e["trial"].as_u64().unwrap()).collect();
    assert!(trials.windows(2).all(|w| w[0] < w[1]) && trials.last() == Some(&3000), "{trials:?}");
    // The arm at a bounded rate: at most 30 scenes in any second (a margin of 2).
    assert!(most_in_a_second(&got.scenes) <= 32);
}

/// A client that connects late (2 s into a paced run of ≈ 5 s, dozens of
/// evaluations in) gets the shown replication's `/eval`, `/eval/trial`
/// and `/events` from the run's start first, each message once and in
/// order, then the rest as they come.
#[test]
fn issue_25_a_late_client_gets_the_evaluations_and_events_so_far() {
    let dir = scratch("issue-25-live-late");
    let out = dir.join("late");
    let run = imsim(
        "run --condition tp --replications 1 --trials 12000 --set evaluation.every=100 --force".split(' '),
    )
    .args(["--out", out.to_str().unwrap(), "--live", "127.0.0.1:0", "--live-pace", "800"]);
    let got = run_watched_after(run, Duration::from_secs(2));
    let trials: Vec<u64> = got.json["/eval"].iter().map(|e| e["trial"].as_u64().unwrap()).collect();
    let every: Vec<u64> = (0..=120).map(|k| k * 100).collect();
    assert_eq!(trials, every, "every evaluation once, in order, from the run's start");
    assert_eq!(got.count["/eval/trial"], every.len());
    // The run start (published before the client came), and the run end.
    assert!(got.count["/events"] >= 2, "{:?}", got.count);
}

/// Issue 37: a client that comes between two evaluations of a slow run
/// gets the board of cells at once (the latest is kept), not at the next
/// evaluation: one replication paced at 100 × real time (2,000 moves a
/// second), its evaluation at trial 0 at once, the next (trial 1,000)
/// seconds after the client came.
#[test]
fn issue_37_a_client_between_two_evaluations_gets_the_cells_at_once() {
    let dir = scratch("issue-37-live-cells");
    let out = dir.join("late");
    let run = imsim("run --condition tp --replications 1 --trials 1000 --force".split(' ')).args([
        "--out",
        out.to_str().unwrap(),
        "--live",
        "127.0.0.1:0",
        "--live-pace",
        "100",
    ]);
    let got = run_watched_after(run, Duration::from_secs(1));
    let cells = &got.json["/experiment/cells"];
    let first = &cells[0]["cells"][0];
    assert_eq!((first["evaluated"].as_u64(), first["trials"].as_f64()), (Some(1), Some(0.0)), "{cells:?}");
    // And the one with the run finished.
    assert_eq!(cells.last().unwrap()["done"], 1, "{cells:?}");
}

/// `imsim resume --live`: a run interrupted at 5,000 moves a group and
/// resumed with the live view serves the shown replication from where it
/// stopped to its end, and writes the files of the same run made in one
/// go without the view. One worker thread, so the shown replication's group
/// (the first) is the one that halts at 5,000 moves, whatever the load (on
/// two threads the other group could halt the run before the shown one had
/// made a trial, and its resume would start at trial 0); paced (16,000
/// moves a second) so that the client subscribes before the resumed run ends.
#[test]
fn issue_25_a_run_resumed_live_writes_the_files_of_an_unwatched_one() {
    let dir = scratch("issue-25-live-resume");
    let (plain, live) = (dir.join("plain"), dir.join("live"));
    let run = |out: &Path| {
        imsim("run --condition tp --replications 2 --trials 3000 --group-size 1 --threads 1".split(' '))
            .args(["--log", "trials", "--force", "--out", out.to_str().unwrap()])
    };
    run(&plain).ok();
    run(&live).args(["--halt-after", "5000"]).interrupted(130);
    let got = run_watched(imsim(["resume", live.to_str().unwrap(), "--live", "127.0.0.1:0"]).args([
        "--live-replication",
        "0",
        "--live-pace",
        "800",
    ]));
    assert_same_run(&plain, &live);
    // /eval: the shown replication's evaluations after the interruption only,
    // rising, up to its end.
    let trials: Vec<u64> = got.json["/eval"].iter().map(|e| e["trial"].as_u64().unwrap()).collect();
    assert!(trials.first().is_some_and(|&t| t > 0), "{trials:?}");
    assert!(trials.windows(2).all(|w| w[0] < w[1]) && trials.last() == Some(&3000), "{trials:?}");
    assert!(got.count.get("/trial").is_some_and(|&n| n > 0), "{:?}", got.count);
    // Resumed again with a bad option: one line (the finished directory is
    // refused before the option is read).
    imsim(["resume", live.to_str().unwrap(), "--live", "127.0.0.1:0", "--live-replication", "7"])
        .refused(2, "there is nothing to resume");
}

/// The most of `times` within any one second.
fn most_in_a_second(times: &[Duration]) -> usize {
    let within =
        |t: &Duration| times.iter().filter(|u| **u >= *t && **u < *t + Duration::from_secs(1)).count();
    times.iter().map(within).max().unwrap_or(0)
}

/// 2 cells × 2 replications of 8,000 trials.
const EXPERIMENT: &str = "seed = 5\ntrials = 8000\nreplications = 2\n\
    [[cells]]\ncondition = \"tp\"\npredictor_lrs = [0.05]\n\
    [[cells]]\ncondition = \"sap-td\"\npredictor_lrs = [0.05]\n";

#[test]
fn issue_25_a_watched_experiment_writes_the_files_of_an_unwatched_one() {
    let dir = scratch("issue-25-live-experiment");
    let file = experiment_file(&dir, "e.toml", EXPERIMENT);
    let (plain, live) = (dir.join("plain"), dir.join("live"));
    let run = |out: &Path| {
        imsim(["experiment", file.to_str().unwrap(), "--group-size", "1", "--threads", "2", "--force"])
            .args(["--out", out.to_str().unwrap()])
    };
    run(&plain).ok();
    // The second replication of the second cell (sap-td), at full speed: its
    // group starts last, once the client is in.
    let got = run_watched(run(&live).args(["--live", "127.0.0.1:0", "--live-replication", "3"]));
    assert_same_run(&plain, &live);
    assert_eq!(got.schemas["/experiment/cells"], "imsim.ExperimentCells");
    let cells = &got.json["/experiment/cells"];
    let last = cells.last().expect("cells messages");
    assert_eq!((last["replications"].as_u64(), last["done"].as_u64()), (Some(4), Some(4)), "{last}");
    let conditions: Vec<&str> =
        last["cells"].as_array().unwrap().iter().map(|c| c["condition"].as_str().unwrap()).collect();
    assert_eq!(conditions, ["tp", "sap-td"]);
    for c in last["cells"].as_array().unwrap() {
        assert_eq!(c["done"], 2, "{c}");
        assert!((0.0..=1.0).contains(&c["learnable_mean"].as_f64().unwrap()) && c["trials"] == 8000.0, "{c}");
    }
    // The rows agree with what the cells said at the end.
    let rows = std::fs::read_to_string(live.join("replications.csv")).unwrap();
    let ttc = column(&rows, "trials_to_criterion");
    let reached = |cell: usize| ttc.iter().skip(2 * cell).take(2).filter(|v| !v.is_empty()).count();
    for (i, c) in last["cells"].as_array().unwrap().iter().enumerate() {
        assert_eq!(c["reached"].as_u64(), Some(reached(i) as u64), "{c}");
    }
    // /eval holds the shown replication's (sap-td #1) evaluations, and the
    // arm came (sampled trials, at full speed) at the bounded rate.
    assert!(got.json["/eval"].iter().any(|e| e["trial"] == 8000));
    assert!(got.count.get("/arm/scene").is_some_and(|&n| n > 0), "{:?}", got.count);
    assert!(most_in_a_second(&got.scenes) <= 32);
}

#[test]
fn issue_25_bad_live_options_are_one_line_and_touch_nothing() {
    let dir = scratch("issue-25-live-bad");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let run =
        |extra: &[&str]| imsim(["run", "--replications", "2", "--trials", "100", "--out", o]).args(extra);
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let busy = format!("127.0.0.1:{}", taken.local_addr().unwrap().port());
    for (extra, says) in [
        (
            &["--live", "127.0.0.1:0", "--live-replication", "2"][..],
            "--live-replication 2: out of range: the run has replications 0..2",
        ),
        (&["--live", busy.as_str()], "cannot serve the live view there"),
        (&["--live", "127.0.0.1"], "expected HOST:PORT"),
        (&["--live-pace", "2"], "--live"),
    ] {
        run(extra).refused(2, says);
        assert!(!out.exists(), "{extra:?}: nothing written");
    }
    let file = experiment_file(&dir, "e.toml", EXPERIMENT);
    let experiment = |extra: &[&str]| imsim(["experiment", file.to_str().unwrap(), "--out", o]).args(extra);
    experiment(&["--live", "127.0.0.1:0", "--live-replication", "4"])
        .refused(2, "out of range: the experiment lists replications 0..4");
    experiment(&["--shard", "2/2", "--live", "127.0.0.1:0"])
        .refused(2, "out of range: shard 2/2 runs replications 2..4");
    assert!(!out.exists());
}

#[test]
fn issue_25_the_live_layout_shows_what_the_live_view_serves() {
    let layout: serde_json::Value =
        serde_json::from_str(include_str!("../schemas/foxglove-live-layout.json")).unwrap();
    let field = |schema: &str, name: &str| {
        let s: serde_json::Value = serde_json::from_str(schema).unwrap();
        s["properties"].get(name).is_some()
    };
    let eval = imsim::log::messages::EVALUATION_SCHEMA;
    let panels = layout["configById"].as_object().unwrap();
    for (id, config) in panels {
        let title = config["lichtblickPanelTitle"].as_str().unwrap_or_else(|| panic!("{id}: no title"));
        assert_eq!(config["foxglovePanelTitle"], title, "{id}");
        let kind = id.split('!').next().unwrap();
        match kind {
            // Live, the x axis may be on the series' own topic (it draws from a socket).
            "Plot" => {
                assert_eq!(
                    (&config["xAxisVal"], &config["xAxisPath"]["value"]),
                    (&"custom".into(), &"/eval.trial".into())
                );
                for p in config["paths"].as_array().unwrap() {
                    let path = p["value"].as_str().unwrap().strip_prefix("/eval.").unwrap();
                    assert!(field(eval, path.split('[').next().unwrap()), "{id}: {path}");
                }
            }
            "RawMessages" => assert_eq!(config["topicPath"], "/eval.trial", "{id}: the count the test reads"),
            "Table" => {
                assert_eq!(config["topicPath"], format!("{}.cells", imsim::live::board::CELLS_TOPIC));
                assert!(field(imsim::live::board::CELLS_SCHEMA, "cells"));
            }
            "3D" => {
                assert_eq!(config["topics"]["/arm/scene"]["visible"], true);
                // No frame named: Lichtblick draws in the only one the scenes
                // use (`FRAME`), and a named frame or a grid in it logs
                // "Frame world not found" until the first scene (issue 37).
                assert!(config.get("followTf").is_none(), "{id}: followTf");
                assert!(config["layers"]["grid"].get("frameId").is_none(), "{id}: grid frameId");
            }
            "RosOut" => assert_eq!(config["topicToRender"], "/events"),
            other => panic!("{id}: a {other} panel the test does not know"),
        }
    }
    let ids = crate::common::layout_panel_ids(&layout);
    assert_eq!(ids, panels.keys().cloned().collect::<Vec<_>>(), "every panel placed once");
}
