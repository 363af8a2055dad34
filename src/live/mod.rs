//! The live view of `imsim run --live` and `imsim experiment --live`: a
//! Foxglove WebSocket server (the `foxglove` crate's) that Lichtblick and
//! Foxglove connect to while the batch runs (docs/logs.md, "Watching a run
//! live").
//!
//! - [`Server`]: the server and its channels, the log's own definitions
//!   ([`crate::log::channels`]) plus the batch-wide `/experiment/cells`
//!   ([`board`]; a run's is its one cell); a loopback address unless
//!   `--live-public`, and no capability a client could change anything with;
//! - [`gate`]: the listener in front of it, which checks each browser's
//!   `Origin` and never lets a client hold the run's end;
//! - [`view`]: [`Live`], the runner's [`Watch`](crate::runner::watch::Watch):
//!   one replication's records at a bounded rate, optionally paced to real
//!   time, and every replication's evaluations for the board of cells;
//! - `replay`: what a client that connects late gets first.
//!
//! It only reads: it gets copies of records, never touches a replication,
//! and encodes nothing while no client subscribes, so every file a run
//! writes is byte for byte the same with `--live` or without.

pub mod board;
pub mod gate;
mod replay;
pub mod view;

pub use gate::Origins;
pub use view::{Live, Subject};

use crate::console::notice;
use crate::error::{Error, Result};
use crate::log::channels::{self, ChannelDef};
use ::foxglove::{Context, RawChannel, WebSocketServer, WebSocketServerHandle};
use gate::Gate;
use std::net::{SocketAddr, TcpListener, ToSocketAddrs};
use std::sync::Arc;
use std::time::Duration;

/// The address `--live` serves on when it names none.
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:8765";

/// Messages queued per client: past this, a client that reads too slowly
/// (or not at all) loses the oldest ones.
pub const QUEUE: usize = 1024;

/// The ports the Foxglove server itself listens on, on loopback, tried in
/// turn: the unprivileged ones of the Fetch standard's "bad port" list,
/// which every browser refuses to open a WebSocket to. Only the [`gate`]
/// connects to that port: a web page that found it could bypass the
/// gate's `Origin` check, and these ports are ones it cannot reach.
pub const INNER_PORTS: [u16; 19] = [
    6665, 6666, 6667, 6668, 6669, 6679, 6697, 1719, 1720, 1723, 2049, 3659, 4045, 4190, 5060, 5061, 6000,
    6566, 10080,
];

/// How long stopping the server waits for its connections to close.
const STOP_WAIT: Duration = Duration::from_secs(1);

/// Where the live view listens: `HOST:PORT` (port 0: a free port, printed).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Address {
    /// The host name or IP address (an IPv6 address in brackets).
    pub host: String,
    /// The port (0: the system picks a free one).
    pub port: u16,
}

impl std::str::FromStr for Address {
    type Err = String;

    /// Parses `HOST:PORT`, e.g. `127.0.0.1:8765`, `localhost:0`, `[::1]:9000`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = |why: &str| {
            format!(
                "expected HOST:PORT after --live (e.g. {DEFAULT_ADDRESS}; port 0 picks a free one), got '{s}': {why}"
            )
        };
        let (host, port) = s.rsplit_once(':').ok_or_else(|| {
            bad("no port (an experiment file goes before --live: imsim experiment FILE --live, or --live=ADDR)")
        })?;
        let port = port.parse::<u16>().map_err(|_| bad("the port is not a number from 0 to 65535"))?;
        let bracketed = host.starts_with('[') && host.ends_with(']');
        if host.is_empty()
            || host == "[]"
            || (host.contains(':') && !bracketed)
            || host.chars().any(char::is_whitespace)
        {
            return Err(bad("no host (an IPv6 address goes in brackets: [::1]:8765)"));
        }
        Ok(Address { host: host.to_string(), port })
    }
}

impl std::fmt::Display for Address {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.host, self.port)
    }
}

impl Address {
    /// The host without an IPv6 address's brackets.
    fn bare_host(&self) -> &str {
        self.host.strip_prefix('[').and_then(|h| h.strip_suffix(']')).unwrap_or(&self.host)
    }
}

/// What `--live`, `--live-public`, `--live-origin`, `--live-replication`
/// and `--live-pace` ask for.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Where to listen.
    pub address: Address,
    /// Whether an address that is not loopback may be served (`--live-public`).
    pub public: bool,
    /// The web pages that may connect besides the ones always allowed.
    pub origins: Origins,
    /// The replication shown move by move: its index in the run (`run`) or
    /// in the experiment's replication list (`experiment`: cells in file
    /// order, then replications; the same in every variant).
    pub replication: u64,
    /// Simulated time per second of wall time for the shown replication,
    /// as a multiple of real time (1: 20 moves a second); none: full speed.
    pub pace: Option<f64>,
}

impl Options {
    /// The options of a live view on `address`, loopback only, showing
    /// replication 0 at full speed.
    pub fn on(address: Address) -> Self {
        Options { address, public: false, origins: Origins::default(), replication: 0, pace: None }
    }
}

/// The listener on `options`' address, after its checks: a host that is
/// not loopback only with `public` (bound first, so that a host that cannot
/// be served says so), and an error that names what is wrong, the host or
/// the port.
fn listen(options: &Options) -> Result<TcpListener> {
    let address = &options.address;
    let fail =
        |why: String| Error::Input(format!("--live {address}: cannot serve the live view there: {why}"));
    let host_hint = "give an address of this machine, e.g. 127.0.0.1 (loopback) or localhost";
    let found: Vec<SocketAddr> = (address.bare_host(), address.port)
        .to_socket_addrs()
        .map_err(|e| fail(format!("the host {} is not found ({e}): {host_hint}", address.host)))?
        .collect();
    if found.is_empty() {
        return Err(fail(format!("the host {} has no address: {host_hint}", address.host)));
    }
    let mut last = None;
    for a in &found {
        match TcpListener::bind(a) {
            Ok(l) => {
                // Bound first, so that a host that cannot be served says so.
                if !options.public
                    && let Some(a) = found.iter().find(|a| !a.ip().is_loopback())
                {
                    return Err(Error::Input(format!(
                        "--live {address}: {} is not a loopback address, and the live view has no password: anyone who can reach it could watch the run; add --live-public to serve it anyway, or use 127.0.0.1",
                        a.ip()
                    )));
                }
                return Ok(l);
            }
            Err(e) => last = Some(e),
        }
    }
    let e = last.expect("found is not empty");
    use std::io::ErrorKind;
    let why = match e.kind() {
        ErrorKind::AddrInUse => {
            format!("{e} (port {} is taken: choose another port, or port 0 for a free one)", address.port)
        }
        ErrorKind::PermissionDenied => format!(
            "{e} (port {} needs privileges: choose a port above 1023, or port 0 for a free one)",
            address.port
        ),
        ErrorKind::InvalidInput
            if found.iter().any(|a| matches!(a, SocketAddr::V6(v) if v.ip().is_unicast_link_local())) =>
        {
            format!(
                "{e} (a link-local IPv6 address needs an interface scope, which --live does not take: {host_hint})"
            )
        }
        _ => format!("{e} (the host {} is not an address of this machine: {host_hint})", address.host),
    };
    Err(fail(why))
}

/// The channels the live view serves, each one of the log's definitions.
pub(crate) struct Channels {
    pub(crate) eval: Arc<RawChannel>,
    pub(crate) eval_trial: Arc<RawChannel>,
    pub(crate) events: Arc<RawChannel>,
    pub(crate) trial: Arc<RawChannel>,
    pub(crate) joints: Arc<RawChannel>,
    pub(crate) scene: Arc<RawChannel>,
    /// `/experiment/cells` (a run's: its one cell).
    pub(crate) cells: Arc<RawChannel>,
}

/// A running live view: a Foxglove WebSocket server on its own context
/// (the SDK's runtime threads; the batch's threads only hand it messages,
/// which a slow client loses, oldest first, past [`QUEUE`] queued), behind
/// the [`gate`] on the user's address. Dropping it closes every connection
/// at once and stops the server, waiting on no client.
pub struct Server {
    options: Options,
    /// The bound port (the chosen one, for port 0).
    port: u16,
    channels: Channels,
    /// `/eval`, `/eval/trial` and `/events` so far, for clients that come late.
    kept: Arc<replay::Kept>,
    gate: Gate,
    handle: Option<WebSocketServerHandle>,
    /// Kept for the channels' life.
    _context: Arc<Context>,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server").field("options", &self.options).field("port", &self.port).finish()
    }
}

/// The Foxglove server behind the gate, on the first free port of
/// [`INNER_PORTS`] (one a browser cannot reach); on a free one of any
/// number, with a warning, when all of them are taken.
fn inner_server(context: &Arc<Context>, kept: &Arc<replay::Kept>) -> Result<WebSocketServerHandle> {
    let start = |port: u16| {
        WebSocketServer::new()
            .context(context)
            .listener(Arc::new(replay::CatchUp(kept.clone())))
            .name(format!("imsim {}", env!("CARGO_PKG_VERSION")))
            // Nothing a client sends can change anything: no publishing,
            // parameters, services, assets or playback control.
            .capabilities([])
            .supported_encodings(Vec::<String>::new())
            .message_backlog_size(QUEUE)
            .bind("127.0.0.1", port)
            .start_blocking()
    };
    if let Some(handle) = INNER_PORTS.iter().find_map(|&port| start(port).ok()) {
        return Ok(handle);
    }
    let handle = start(0).map_err(|e| Error::Output(format!("cannot start the live view's server: {e}")))?;
    notice::warn(&format!(
        "live view: the ports browsers refuse are all taken, so its server listens on 127.0.0.1:{}, which a web page that finds it could read without the Origin check",
        handle.port()
    ));
    Ok(handle)
}

fn channel(context: &Arc<Context>, def: ChannelDef) -> Result<Arc<RawChannel>> {
    context
        .channel_builder(def.topic)
        .schema(def.schema)
        .message_encoding(def.message_encoding)
        .build_raw()
        .map_err(|e| Error::Output(format!("cannot open the live channel {}: {e}", def.topic)))
}

impl Server {
    /// Starts the server `options` asks for, with the log's channels and
    /// `/experiment/cells`; prints its
    /// address as one line on stderr (`imsim: live view on ws://HOST:PORT …`).
    /// An address that cannot be served (in use, unknown host) is one line
    /// of error.
    pub fn start(options: &Options) -> Result<Server> {
        let context = Context::new();
        let all =
            channels::all().into_iter().map(|def| channel(&context, def)).collect::<Result<Vec<_>>>()?;
        let [eval, eval_trial, events, trial, joints, scene]: [Arc<RawChannel>; 6] =
            all.try_into().map_err(|_| Error::Output("the log's channels changed".into()))?;
        let cells = channel(&context, board::channel())?;
        let kept = replay::Kept::new(&[
            (&eval, replay::KEPT),
            (&eval_trial, replay::KEPT),
            (&events, replay::KEPT),
            (&cells, 1),
        ]);
        let address = &options.address;
        let listener = listen(options)?;
        // The server itself, on a loopback port only the gate uses.
        let handle = inner_server(&context, &kept)?;
        let gate = Gate::start(listener, handle.port(), options.origins.clone())
            .map_err(|e| Error::Output(format!("--live {address}: cannot start the live view: {e}")))?;
        let port = gate.local.port();
        let url = format!("ws://{}:{port}", address.host);
        let encoded: String = url
            .chars()
            .map(|c| match c {
                ':' => "%3A".to_string(),
                '/' => "%2F".to_string(),
                '[' => "%5B".to_string(),
                ']' => "%5D".to_string(),
                c => c.to_string(),
            })
            .collect();
        notice::note(&format!(
            "live view on {url} (replication {}{}): open <Lichtblick or https://app.foxglove.dev>/?ds=foxglove-websocket&ds.url={encoded} with schemas/foxglove-live-layout.json",
            options.replication,
            options.pace.map_or(String::new(), |p| format!(", paced at {p}x real time")),
        ));
        if !gate.local.ip().is_loopback() {
            notice::warn(&format!(
                "the live view is public on {address} ({}): anyone who can reach this address can watch the run (the Foxglove WebSocket protocol has no password)",
                gate.local
            ));
        }
        let channels = Channels { eval, eval_trial, events, trial, joints, scene, cells };
        Ok(Server {
            options: options.clone(),
            port,
            channels,
            kept,
            gate,
            handle: Some(handle),
            _context: context,
        })
    }

    /// The bound port.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// What the live view was asked for.
    pub fn options(&self) -> &Options {
        &self.options
    }

    pub(crate) fn channels(&self) -> &Channels {
        &self.channels
    }

    /// Sends `msg` on `channel`, one of `/eval`, `/eval/trial`, `/events`
    /// and `/experiment/cells` (its latest only), and keeps it for the
    /// clients that subscribe later.
    pub(crate) fn publish_kept(&self, channel: &RawChannel, msg: &[u8]) {
        self.kept.publish(channel, msg);
    }
}

impl Drop for Server {
    /// Stops the server: lets what it queued reach the clients that read
    /// (`Gate::drain`, at most `STOP_WAIT`, 1 s: the server itself drops its
    /// queues when it stops), closes every connection at once (the gate's
    /// sockets), then waits at most `STOP_WAIT` again for the server's
    /// tasks to end (they end as their sockets close). Neither wait depends
    /// on what a client does.
    fn drop(&mut self) {
        // What the server queued for clients that read goes out first
        // (bounded: a client that does not read holds nothing).
        self.gate.drain(STOP_WAIT);
        self.gate.close();
        if let Some(handle) = self.handle.take() {
            let stopping = handle.stop();
            let (done, stopped) = std::sync::mpsc::channel();
            let waiting = std::thread::Builder::new().name("imsim-live-stop".into()).spawn(move || {
                stopping.wait_blocking();
                let _ = done.send(());
            });
            if waiting.is_ok() {
                let _ = stopped.recv_timeout(STOP_WAIT);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_host_and_port() {
        let a: Address = "127.0.0.1:8765".parse().unwrap();
        assert_eq!(a, Address { host: "127.0.0.1".into(), port: 8765 });
        assert_eq!(a.to_string(), "127.0.0.1:8765");
        assert_eq!("localhost:0".parse::<Address>().unwrap().port, 0);
        assert_eq!("[::1]:9000".parse::<Address>().unwrap().host, "[::1]");
        for bad in
            ["8765", "127.0.0.1", ":8765", "127.0.0.1:", "127.0.0.1:65536", "::1:80", "a b:1", "h:-1", "[]:0"]
        {
            let e = bad.parse::<Address>().unwrap_err();
            assert!(e.contains("expected HOST:PORT") && !e.contains('\n'), "{bad}: {e}");
        }
    }

    #[test]
    fn a_port_in_use_is_one_line_of_error() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = taken.local_addr().unwrap().port();
        let options = Options::on(Address { host: "127.0.0.1".into(), port });
        let e = Server::start(&options).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let text = e.to_string();
        assert!(text.contains(&format!("--live 127.0.0.1:{port}")) && !text.contains('\n'), "{text}");
        let server = Server::start(&Options { address: "127.0.0.1:0".parse().unwrap(), ..options }).unwrap();
        assert!(server.port() != 0 && server.port() != port);
        assert_eq!(server.channels().cells.topic(), board::CELLS_TOPIC);
    }
}
