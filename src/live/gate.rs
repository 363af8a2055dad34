//! The live view's front door: the listener on the address `--live` names,
//! in front of the Foxglove server (which listens on a loopback port of
//! its own, one browsers refuse: [`super::INNER_PORTS`]). The `foxglove` crate's server has no hook into its
//! WebSocket handshake and waits on every client when it stops, so the
//! gate does both jobs itself:
//!
//! - it reads each connection's HTTP upgrade request and refuses, with
//!   `403 Forbidden` and before any WebSocket frame, an `Origin` that is
//!   not allowed ([`Origins`]);
//! - it relays the bytes of an accepted connection to the server and back
//!   on two threads of its own, and `Gate::close` shuts every relayed
//!   socket down at once. A client that never reads blocks only its own
//!   relay thread; the server then drops its messages (its queue is
//!   bounded), and the run's end or a signal never waits on it.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::{Ipv4Addr, Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The longest HTTP request head the gate reads (a browser's is < 2 KiB).
const MAX_HEAD: usize = 16 * 1024;

/// How long a connection may take to send its request head.
const HEAD_TIMEOUT: Duration = Duration::from_secs(10);

/// How often the accepting thread looks at the stop flag.
const POLL: Duration = Duration::from_millis(25);

/// [`Gate::drain`]: the server's messages have all gone out once nothing
/// has gone to any client for this long.
const QUIET: Duration = Duration::from_millis(250);

/// The Foxglove app's origin, always allowed.
pub const FOXGLOVE_APP: &str = "https://app.foxglove.dev";

/// The `Origin`s a connection may come from: none (a client that is not a
/// browser), a loopback one (`http(s)://localhost`, `127.x.x.x` or `[::1]`,
/// any port), `file://` (the desktop apps), [`FOXGLOVE_APP`], and the
/// ones `--live-origin` names.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Origins {
    /// The extra origins, normalised by [`normalise`].
    pub named: Vec<String>,
}

impl Origins {
    /// Whether a request with the `Origin` header `origin` (none: absent)
    /// may connect.
    pub fn allows(&self, origin: Option<&str>) -> bool {
        let Some(origin) = origin else { return true };
        let Ok(o) = normalise(origin) else { return false };
        o == "file://" || o == FOXGLOVE_APP || loopback_origin(&o) || self.named.contains(&o)
    }
}

/// `scheme://host[:port]` in lower case, without a trailing `/`; an error
/// (what is wrong) for anything else, e.g. a path or a missing scheme.
pub fn normalise(origin: &str) -> Result<String, String> {
    let o = origin.trim().to_ascii_lowercase();
    let Some((scheme, rest)) = o.split_once("://") else {
        return Err("expected SCHEME://HOST[:PORT], e.g. https://example.org".into());
    };
    let rest = rest.strip_suffix('/').unwrap_or(rest);
    if scheme.is_empty() || !scheme.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)) {
        return Err("the scheme is not a scheme".into());
    }
    if rest.contains(['/', '?', '#', '@']) || rest.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return Err("an origin has no path, query, user or spaces".into());
    }
    if rest.is_empty() && scheme != "file" {
        return Err("no host".into());
    }
    Ok(format!("{scheme}://{rest}"))
}

/// Whether the normalised origin `o` is an http(s) origin on a loopback host.
fn loopback_origin(o: &str) -> bool {
    let Some(rest) = o.strip_prefix("http://").or_else(|| o.strip_prefix("https://")) else {
        return false;
    };
    let host = match rest.strip_prefix('[') {
        Some(v6) => v6.split_once(']').map_or("", |(h, _)| h),
        None => rest.split(':').next().unwrap_or(""),
    };
    host == "localhost"
        || host.ends_with(".localhost")
        || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The sockets of the connections being relayed, to shut down at the end.
#[derive(Default)]
struct Relayed {
    /// Set by [`Gate::close`]: a connection that comes after is shut at once.
    closed: bool,
    /// The next connection's key.
    next: u64,
    /// Each connection's two sockets (client, server), by key.
    sockets: BTreeMap<u64, [TcpStream; 2]>,
    /// When bytes last went from the server to a client.
    sent: Option<Instant>,
}

type Open = Arc<Mutex<Relayed>>;

fn lock(open: &Open) -> MutexGuard<'_, Relayed> {
    open.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A running gate: its listener's thread and the connections it relays.
pub(crate) struct Gate {
    /// The address it listens on (the chosen port, for port 0).
    pub(crate) local: SocketAddr,
    stop: Arc<AtomicBool>,
    open: Open,
    accepting: Option<JoinHandle<()>>,
}

impl Gate {
    /// Starts relaying the connections `listener` accepts to the server on
    /// `127.0.0.1:inner`, each checked against `origins`.
    pub(crate) fn start(listener: TcpListener, inner: u16, origins: Origins) -> std::io::Result<Gate> {
        listener.set_nonblocking(true)?;
        let local = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let open: Open = Arc::default();
        let refused: Arc<Mutex<Vec<String>>> = Arc::default();
        let (stop2, open2) = (stop.clone(), open.clone());
        let accepting = std::thread::Builder::new().name("imsim-live-gate".into()).spawn(move || {
            while !stop2.load(Ordering::Relaxed) {
                match listener.accept() {
                    Ok((client, _)) => {
                        let (open, origins, refused) = (open2.clone(), origins.clone(), refused.clone());
                        let _ = std::thread::Builder::new()
                            .name("imsim-live-client".into())
                            .spawn(move || serve(client, inner, &origins, &open, &refused));
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(POLL),
                    // E.g. out of file descriptors: try again a little later.
                    Err(_) => std::thread::sleep(POLL),
                }
            }
        })?;
        Ok(Gate { local, stop, open, accepting: Some(accepting) })
    }

    /// Waits, at most `bound`, until nothing has gone from the server to any
    /// client for [`QUIET`]: what the server had queued for a client that
    /// reads has then reached it (the server drops its queues when it
    /// stops). A client that does not read is quiet at once: it holds
    /// nothing.
    pub(crate) fn drain(&self, bound: Duration) {
        let start = Instant::now();
        loop {
            let (any, sent) = {
                let open = lock(&self.open);
                (!open.sockets.is_empty(), open.sent)
            };
            // Quiet since the last byte, or since the drain began.
            let quiet = sent.map_or(start, |t| t.max(start)).elapsed() >= QUIET;
            if !any || quiet || start.elapsed() >= bound {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Stops accepting and shuts every relayed connection down (both ways,
    /// at once: a relay blocked on a client that never reads returns).
    pub(crate) fn close(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.accepting.take() {
            let _ = t.join();
        }
        let mut open = lock(&self.open);
        open.closed = true;
        for s in std::mem::take(&mut open.sockets).values().flatten() {
            let _ = s.shutdown(Shutdown::Both);
        }
    }
}

impl Drop for Gate {
    fn drop(&mut self) {
        self.close();
    }
}

/// One connection: its request head read and checked, then relayed to the
/// server both ways until either side ends or the gate closes.
fn serve(client: TcpStream, inner: u16, origins: &Origins, open: &Open, refused: &Mutex<Vec<String>>) {
    let _ = client.set_nonblocking(false);
    let _ = client.set_read_timeout(Some(HEAD_TIMEOUT));
    let Some(head) = read_head(&client) else { return };
    let origin = match origin_of(&head) {
        Ok(o) => o,
        Err(()) => return refuse(client, "more than one Origin header"),
    };
    if !origins.allows(origin.as_deref()) {
        let origin = origin.unwrap_or_default();
        let mut seen = refused.lock().unwrap_or_else(PoisonError::into_inner);
        if !seen.contains(&origin) {
            let quoted = crate::console::print::quoted(&origin);
            crate::console::notice::note(&format!(
                "live view: refused a connection from a web page at {quoted} (allow it with --live-origin {quoted})"
            ));
            seen.push(origin.clone());
        }
        return refuse(
            client,
            &format!("the origin {origin} is not allowed (imsim --live-origin allows one)"),
        );
    }
    let Ok(server) = TcpStream::connect((Ipv4Addr::LOCALHOST, inner)) else { return };
    let _ = client.set_read_timeout(None);
    let (Ok(c2), Ok(s2), Ok(c3), Ok(s3)) =
        (client.try_clone(), server.try_clone(), client.try_clone(), server.try_clone())
    else {
        return;
    };
    let key = {
        let mut open = lock(open);
        if open.closed {
            return;
        }
        let key = open.next;
        open.next += 1;
        open.sockets.insert(key, [c3, s3]);
        key
    };
    let _ = client.set_nodelay(true);
    let mut to_server = &server;
    if to_server.write_all(&head).is_ok() {
        let sent = open.clone();
        let back = std::thread::Builder::new()
            .name("imsim-live-relay".into())
            .spawn(move || relay(s2, c2, Some(&sent)));
        relay(client, server, None);
        if let Ok(t) = back {
            let _ = t.join();
        }
    }
    lock(open).sockets.remove(&key);
}

/// Copies `from` to `to` until either ends, then shuts both down; notes in
/// `sent` when bytes went (the server-to-client direction).
fn relay(mut from: TcpStream, mut to: TcpStream, sent: Option<&Open>) {
    let mut buf = vec![0u8; 64 * 1024];
    while let Ok(n) = from.read(&mut buf) {
        if n == 0 || to.write_all(&buf[..n]).is_err() {
            break;
        }
        if let Some(open) = sent {
            lock(open).sent = Some(Instant::now());
        }
    }
    let _ = from.shutdown(Shutdown::Both);
    let _ = to.shutdown(Shutdown::Both);
}

/// The bytes of the request head (through its blank line) and any that
/// came after it, or none for a connection that sends no complete head.
fn read_head(mut client: &TcpStream) -> Option<Vec<u8>> {
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 1024];
    loop {
        let n = client.read(&mut buf).ok().filter(|&n| n > 0)?;
        head.extend_from_slice(&buf[..n]);
        if head.windows(4).any(|w| w == b"\r\n\r\n") {
            return Some(head);
        }
        if head.len() > MAX_HEAD {
            return None;
        }
    }
}

/// The `Origin` header of a request head (none: absent); an error if it
/// appears twice.
fn origin_of(head: &[u8]) -> Result<Option<String>, ()> {
    let end = head.windows(4).position(|w| w == b"\r\n\r\n").unwrap_or(head.len());
    let text = String::from_utf8_lossy(&head[..end]);
    let mut found = None;
    for line in text.split("\r\n").skip(1) {
        if let Some((name, value)) = line.split_once(':')
            && name.trim().eq_ignore_ascii_case("origin")
        {
            if found.is_some() {
                return Err(());
            }
            found = Some(value.trim().to_string());
        }
    }
    Ok(found)
}

/// Answers `403 Forbidden` with `why`, and closes.
fn refuse(mut client: TcpStream, why: &str) {
    let body = format!("imsim: {why}\n");
    let _ = write!(
        client,
        "HTTP/1.1 403 Forbidden\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    let _ = client.shutdown(Shutdown::Both);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn origins_allowed_are_none_loopback_the_app_and_the_named_ones() {
        let o = Origins { named: vec![normalise("https://viewer.example.org/").unwrap()] };
        for ok in [
            None,
            Some("http://localhost:8080"),
            Some("http://LOCALHOST"),
            Some("https://127.0.0.1:3000"),
            Some("http://127.1.2.3"),
            Some("http://[::1]:5173"),
            Some("https://app.foxglove.dev"),
            Some("file://"),
            Some("https://viewer.example.org"),
        ] {
            assert!(o.allows(ok), "{ok:?}");
        }
        for bad in [
            "http://evil.example",
            "null",
            "http://localhost.evil.example",
            "http://127.0.0.1.evil.example",
            "https://app.foxglove.dev.evil.example",
            "http://[::2]",
            "https://viewer.example.org:444",
            "",
        ] {
            assert!(!o.allows(Some(bad)), "{bad}");
        }
    }

    #[test]
    fn an_origin_is_a_scheme_a_host_and_a_port() {
        assert_eq!(normalise("HTTPS://Example.org/").unwrap(), "https://example.org");
        for bad in ["example.org", "https://", "https://a.org/path", "http://a b", "://a"] {
            assert!(normalise(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_origin_header_is_found_once() {
        let head = b"GET / HTTP/1.1\r\nHost: x\r\norigin: http://a.org\r\n\r\n";
        assert_eq!(origin_of(head), Ok(Some("http://a.org".into())));
        assert_eq!(origin_of(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n"), Ok(None));
        assert_eq!(origin_of(b"GET / HTTP/1.1\r\nOrigin: a\r\nOrigin: b\r\n\r\n"), Err(()));
    }
}
