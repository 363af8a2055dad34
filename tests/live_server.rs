//! The live view's server (issue 38): it serves loopback unless told
//! otherwise, offers a client nothing that could change the run, refuses
//! web pages it does not know during the handshake, and never lets a
//! client that does not read hold the run's end or an interruption. Each
//! class is tried with several members (addresses, requests, origins,
//! silent clients), and every watched run writes the files of an unwatched one.

use crate::common::{Imsim, assert_same_files, imsim, scratch, send_signal, stderr};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// `imsim` with `args` (words), then `--force --out DIR`.
fn with_out(args: &str, out: &Path) -> Imsim {
    imsim(args.split_whitespace()).args(["--force", "--out", out.to_str().unwrap()])
}

/// Starts `imsim args` and reads, from its stderr, the port its live view
/// names; returns the child, the port and the thread that reads the rest
/// of stderr (every line, the ones before the port's too).
fn start_watched(run: Imsim) -> (Child, u16, std::thread::JoinHandle<Vec<String>>) {
    let mut child = run.spawn(Stdio::null());
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let mut seen = Vec::new();
    let port = loop {
        let line = lines.next().expect("a line naming the port").unwrap();
        seen.push(line.clone());
        if let Some(rest) = line.split("live view on ws://").nth(1) {
            let port = rest.split(':').nth(1).and_then(|p| p.split(' ').next()).unwrap();
            break port.parse().unwrap();
        }
    };
    // Read on (so the child never blocks on a full pipe), and kept.
    let rest = std::thread::spawn(move || {
        seen.extend(lines.map_while(Result::ok));
        seen
    });
    (child, port, rest)
}

/// Opens a WebSocket to the live view as Lichtblick does, with `origin`
/// as the browser's `Origin` header, if any.
fn connect(port: u16, origin: Option<&str>) -> Result<WebSocket<TcpStream>, tungstenite::Error> {
    let stream = TcpStream::connect(("127.0.0.1", port)).expect("connect to the live view");
    stream.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let mut request = format!("ws://127.0.0.1:{port}").into_client_request().unwrap();
    request.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    if let Some(o) = origin {
        request.headers_mut().insert("Origin", o.parse().unwrap());
    }
    tungstenite::client(request, stream).map(|(socket, _)| socket).map_err(|e| match e {
        tungstenite::HandshakeError::Failure(e) => e,
        tungstenite::HandshakeError::Interrupted(_) => panic!("a blocking handshake"),
    })
}

/// Reads text messages until one of op `op`; returns it.
fn read_op(socket: &mut WebSocket<TcpStream>, op: &str) -> serde_json::Value {
    loop {
        if let Message::Text(t) = socket.read().expect("the server's messages") {
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            if v["op"] == op {
                return v;
            }
        }
    }
}

/// Subscribes to every channel the server advertised in `advertise`.
fn subscribe_all(socket: &mut WebSocket<TcpStream>, advertise: &serde_json::Value) {
    let subscriptions: Vec<serde_json::Value> = advertise["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| serde_json::json!({ "id": c["id"], "channelId": c["id"] }))
        .collect();
    let subscribe = serde_json::json!({ "op": "subscribe", "subscriptions": subscriptions });
    socket.send(Message::Text(subscribe.to_string().into())).unwrap();
}

/// Waits for `child` to end, at most `limit`; its exit code, or none if it
/// was still running (then it is killed).
fn wait_at_most(child: &mut Child, limit: Duration) -> Option<i32> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status.code().unwrap_or(-1));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

#[test]
fn issue_38_only_loopback_is_served_unless_asked_and_a_bad_host_is_said_to_be_the_host() {
    let dir = scratch("issue-38-live-addresses");
    let out = dir.join("out");
    let run = |extra: &[&str]| {
        imsim(["run", "--replications", "1", "--trials", "200", "--out", out.to_str().unwrap()])
            .args(extra)
            .args(["--force"])
    };
    // Not loopback: refused without --live-public, before anything is written.
    for addr in ["0.0.0.0:0", "[::]:0"] {
        let err = run(&["--live", addr]).refused(2, "");
        // Where the system has no IPv6, `[::]` cannot be bound: a host error.
        assert!(err.contains("--live-public") || err.contains("the host [::]"), "{addr}: {err}");
        assert!(!out.exists(), "{addr}: nothing written");
    }
    // With it: a warning naming the address, and the run goes on.
    let err = stderr(&run(&["--live", "0.0.0.0:0", "--live-public"]).ok());
    let warning = err.lines().find(|l| l.contains("warning")).unwrap_or_else(|| panic!("no warning: {err}"));
    assert!(warning.contains("0.0.0.0") && warning.contains("anyone who can reach"), "{warning}");
    // A host that cannot be served is said to be the host, never the port.
    for addr in ["example.invalid:0", "10.255.255.1:0", "[fe80::1]:0", "[]:0"] {
        let err = run(&["--live", addr, "--live-public"]).refused(2, "host");
        assert!(!err.contains("choose another port"), "{addr}: {err}");
    }
    // A port that cannot be served is said to be the port.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let busy = format!("127.0.0.1:{}", taken.local_addr().unwrap().port());
    let err = run(&["--live", &busy]).refused(2, "choose another port");
    assert!(!err.contains("host"), "{err}");
    // The pace has stated bounds; a file after --live is said to go before it.
    for pace in ["5e-324", "0.001", "2000000"] {
        let err =
            run(&["--live", "127.0.0.1:0", "--live-pace", pace]).refused(2, "expected a number from 0.01");
        assert!(err.contains("1000000"), "{pace}: {err}");
    }
    imsim(["experiment", "--live", "small.toml"]).refused(2, "an experiment file goes before --live");
}

/// Every kind of request a client of the protocol can make that is not a
/// subscription: publishing (advertise, data, unadvertise), parameters,
/// services, assets, the connection graph, playback control, and junk.
fn every_request() -> Vec<Message> {
    let text = |v: serde_json::Value| Message::Text(v.to_string().into());
    let binary = |op: u8, rest: &[u8]| Message::Binary([&[op][..], rest].concat().into());
    vec![
        text(serde_json::json!({ "op": "advertise", "channels": [{
            "id": 7, "topic": "/eval", "encoding": "json", "schemaName": "imsim.Evaluation" }] })),
        binary(1, &[7, 0, 0, 0, b'{', b'}']),
        text(serde_json::json!({ "op": "unadvertise", "channelIds": [7] })),
        text(serde_json::json!({ "op": "getParameters", "parameterNames": ["selector.tau"], "id": "g" })),
        text(
            serde_json::json!({ "op": "setParameters", "parameters": [{ "name": "selector.tau", "value": 1.0 }], "id": "s" }),
        ),
        text(serde_json::json!({ "op": "subscribeParameterUpdates", "parameterNames": ["selector.tau"] })),
        text(serde_json::json!({ "op": "unsubscribeParameterUpdates", "parameterNames": ["selector.tau"] })),
        binary(2, &[1, 0, 0, 0, 1, 0, 0, 0, 4, 0, 0, 0, b'j', b's', b'o', b'n', b'{', b'}']),
        text(serde_json::json!({ "op": "fetchAsset", "uri": "file:///etc/passwd", "requestId": 1 })),
        text(serde_json::json!({ "op": "subscribeConnectionGraph" })),
        text(serde_json::json!({ "op": "unsubscribeConnectionGraph" })),
        binary(3, &[1, 0, 0, 128, 63, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]),
        text(serde_json::json!({ "op": "frobnicate" })),
        Message::Text("{not json".into()),
    ]
}

#[test]
fn issue_38_a_client_is_offered_no_capability_and_no_request_changes_the_run() {
    let dir = scratch("issue-38-live-requests");
    let (plain, live) = (dir.join("plain"), dir.join("live"));
    let args = "run --condition sap --replications 2 --trials 3000 --group-size 1 --threads 2 --log trials";
    with_out(args, &plain).ok();
    let (mut child, port, _) =
        start_watched(with_out(args, &live).args(["--live", "127.0.0.1:0", "--live-pace", "400"]));
    let mut socket = connect(port, None).expect("the handshake Lichtblick makes");
    let info = read_op(&mut socket, "serverInfo");
    assert_eq!(info["capabilities"], serde_json::json!([]), "{info}");
    let advertise = read_op(&mut socket, "advertise");
    subscribe_all(&mut socket, &advertise);
    for request in every_request() {
        socket.send(request).unwrap();
    }
    // The client goes on reading to the run's end.
    let mut data = 0;
    while let Ok(m) = socket.read() {
        data += usize::from(matches!(m, Message::Binary(_)));
    }
    assert!(data > 0, "the subscription still served");
    assert_eq!(wait_at_most(&mut child, Duration::from_secs(120)), Some(0));
    assert_same_files(&plain, &live, "with --live");
}

#[test]
fn issue_38_a_web_page_connects_only_from_an_origin_it_is_allowed() {
    let dir = scratch("issue-38-live-origin");
    let out = dir.join("out");
    let args = with_out("run --replications 1 --trials 4000 --live-pace 100", &out).args([
        "--live",
        "127.0.0.1:0",
        "--live-origin",
        "https://viewer.example.org/",
    ]);
    let (mut child, port, stderr) = start_watched(args);
    for allowed in [
        None,
        Some("http://localhost:8080"),
        Some("http://127.0.0.1:3000"),
        Some("http://[::1]:5173"),
        Some("https://app.foxglove.dev"),
        Some("https://viewer.example.org"),
    ] {
        let mut socket = connect(port, allowed).unwrap_or_else(|e| panic!("{allowed:?}: {e}"));
        read_op(&mut socket, "serverInfo");
    }
    let refused =
        ["http://evil.example", "null", "http://localhost.evil.example", "https://viewer.example.org:8443"];
    for origin in refused.iter().chain(&refused) {
        match connect(port, Some(origin)) {
            Err(tungstenite::Error::Http(response)) => assert_eq!(response.status(), 403, "{origin}"),
            other => panic!("{origin}: {:?}", other.map(|_| "accepted")),
        }
    }
    // The server behind the gate listens where no browser can connect: a
    // port of the Fetch standard's "bad port" list.
    let inner: Vec<u16> = listening_ports(child.id()).into_iter().filter(|&p| p != port).collect();
    let _ = child.kill();
    let _ = child.wait();
    assert!(inner.len() == 1 && FETCH_BAD_PORTS.contains(&inner[0]), "the process also listens on {inner:?}");
    // Each refused origin said once, with the option that allows it.
    let lines = stderr.join().unwrap();
    for origin in refused {
        let said: Vec<&String> = lines.iter().filter(|l| l.contains(&format!("'{origin}'"))).collect();
        assert_eq!(said.len(), 1, "{origin}: {lines:?}");
        assert!(said[0].contains(&format!("--live-origin '{origin}'")), "{}", said[0]);
    }
}

/// The ports a browser never opens a connection to (the Fetch standard,
/// "port blocking"; Chromium's `kRestrictedPorts`, Firefox's banned ports).
const FETCH_BAD_PORTS: &[u16] = &[
    1, 7, 9, 11, 13, 15, 17, 19, 20, 21, 22, 23, 25, 37, 42, 43, 53, 69, 77, 79, 87, 95, 101, 102, 103, 104,
    109, 110, 111, 113, 115, 117, 119, 123, 135, 137, 139, 143, 161, 179, 389, 427, 465, 512, 513, 514, 515,
    526, 530, 531, 532, 540, 548, 554, 556, 563, 587, 601, 636, 989, 990, 993, 995, 1719, 1720, 1723, 2049,
    3659, 4045, 4190, 5060, 5061, 6000, 6566, 6665, 6666, 6667, 6668, 6669, 6679, 6697, 10080,
];

/// The TCP ports process `pid` listens on (Linux: its socket inodes among
/// the listening sockets of `/proc/net/tcp` and `tcp6`).
fn listening_ports(pid: u32) -> Vec<u16> {
    let inodes: Vec<String> = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .filter_map(|fd| std::fs::read_link(fd.ok()?.path()).ok())
        .filter_map(|link| Some(link.to_str()?.strip_prefix("socket:[")?.strip_suffix(']')?.to_string()))
        .collect();
    let mut ports = Vec::new();
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        for line in std::fs::read_to_string(table).unwrap_or_default().lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() > 9 && f[3] == "0A" && inodes.iter().any(|i| i == f[9]) {
                ports.push(u16::from_str_radix(f[1].rsplit(':').next().unwrap(), 16).unwrap());
            }
        }
    }
    ports
}

/// `clients` connect, subscribe to every channel and then never read:
/// the run still ends (and, `interrupt`ed, still stops) while they are
/// connected, with the files of an unwatched run.
fn silent_clients_hold_nothing(name: &str, clients: usize, interrupt: bool) {
    let dir = scratch(name);
    let (plain, live) = (dir.join("plain"), dir.join("live"));
    // Evaluations at every trial: ≈ 10 MB for each client, past any socket's buffers.
    let trials = if interrupt { "200000" } else { "30000" };
    let args = format!(
        "run --replications 1 --trials {trials} --threads 1 --set evaluation.every=1 --set evaluation.trials=1"
    );
    if !interrupt {
        with_out(&args, &plain).ok();
    }
    let (mut child, port, _) = start_watched(with_out(&args, &live).args(["--live", "127.0.0.1:0"]));
    let silent: Vec<WebSocket<TcpStream>> = (0..clients)
        .map(|_| {
            let mut socket = connect(port, None).unwrap();
            let advertise = read_op(&mut socket, "advertise");
            subscribe_all(&mut socket, &advertise);
            socket
        })
        .collect();
    if interrupt {
        std::thread::sleep(Duration::from_secs(1));
        send_signal(child.id(), "INT");
    }
    // The clients stay connected, unread, all the while.
    let code = wait_at_most(&mut child, Duration::from_secs(90));
    drop(silent);
    if interrupt {
        assert_eq!(code, Some(130), "SIGINT stopped the run, clients or not");
        assert!(live.join("checkpoint/manifest.json").exists());
    } else {
        assert_eq!(code, Some(0), "the run ended, clients or not");
        assert_same_files(&plain, &live, "with --live");
    }
}

#[test]
fn issue_38_clients_that_never_read_never_hold_the_run_end() {
    silent_clients_hold_nothing("issue-38-live-silent-end", 3, false);
}

#[test]
fn issue_38_clients_that_never_read_never_hold_an_interruption() {
    silent_clients_hold_nothing("issue-38-live-silent-sigint", 3, true);
}
