//! The live view: a Foxglove WebSocket server carrying the log's channels as the recorder
//! writes them, so Foxglove or Lichtblick can watch a run as it happens. It speaks the
//! protocol's version 1 under both of its subprotocol names, `foxglove.websocket.v1`
//! (Lichtblick, older Foxglove) and `foxglove.sdk.v1` (Foxglove's SDK and app 2.x).
//! Foxglove's own Rust SDK offers only the second, which Lichtblick cannot open.
//!
//! The server advertises the `time` capability and sends the log time (simulation time on
//! the log's epoch, the clock of the file) before the first message of each tick, so a
//! viewer plays the run on simulated time: its 3D panel looks up `/tf` at the run's time
//! and its plots put each message at its tick, not at the moment it arrived.
//!
//! A crate of its own: it knows nothing of MCAP, the interface or physics, only channels
//! and their messages' bytes. The recorder's writer feeds it (after the file), in the
//! recorder's process, never on the plant's path. Each viewer has its own thread and
//! a bounded queue that drops its oldest messages when the viewer falls behind; the log is
//! written before a viewer is offered anything and never waits for one.

use std::collections::{BTreeMap, VecDeque};
use std::fmt;
use std::io::ErrorKind;
use std::net::{TcpListener, TcpStream};
use std::str::FromStr;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use serde_json::{json, Value};
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

/// The subprotocols spoken (the same messages under two names), in order of preference.
pub const SUBPROTOCOLS: [&str; 2] = ["foxglove.websocket.v1", "foxglove.sdk.v1"];
/// Messages queued per viewer before its oldest are dropped (about 1 s of a run's topics).
const VIEWER_BACKLOG: usize = 2048;
/// Viewers at once; one more is refused with a status message.
const MAX_VIEWERS: usize = 16;
/// The largest message a viewer may send (subscriptions are small JSON).
const MAX_CLIENT_MESSAGE: usize = 64 << 10;
/// How long a connection may take over its handshake.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(5);
/// How often idle threads look for work and for the end.
const POLL: Duration = Duration::from_millis(5);

/// Where the live view listens: `[ADDR:]PORT`, ADDR 127.0.0.1 unless given (a bench that
/// should be watched from another host says `0.0.0.0:PORT`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveAddr {
    pub host: String,
    pub port: u16,
}

impl FromStr for LiveAddr {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (host, port) = match s.rsplit_once(':') {
            Some((h, p)) => (h.trim_matches(['[', ']']).to_string(), p),
            None => ("127.0.0.1".to_string(), s),
        };
        let port = port.parse::<u16>().map_err(|_| {
            format!("{s}: expected [ADDR:]PORT, e.g. 8765 or 0.0.0.0:8765 (PORT 0..65535)")
        })?;
        if host != "localhost" && host.parse::<std::net::IpAddr>().is_err() {
            return Err(format!(
                "{s}: ADDR must be an IP address (127.0.0.1, 0.0.0.0, ::1) or localhost"
            ));
        }
        Ok(LiveAddr { host, port })
    }
}

impl fmt::Display for LiveAddr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.host.contains(':') {
            write!(f, "[{}]:{}", self.host, self.port)
        } else {
            write!(f, "{}:{}", self.host, self.port)
        }
    }
}

/// One viewer's side of the server: its subscriptions and its queue of frames.
struct Viewer {
    /// Channel id → subscription id.
    subscriptions: Mutex<BTreeMap<u16, u32>>,
    queue: Mutex<VecDeque<Vec<u8>>>,
    ready: Condvar,
    dropped: AtomicU64,
}

/// What the accept thread, the viewers' threads and the writer share.
struct Shared {
    /// The `advertise` message (every channel), sent to each viewer on connect.
    advertise: Mutex<Value>,
    channel_ids: Mutex<Vec<u16>>,
    viewers: Mutex<Vec<Arc<Viewer>>>,
    /// Subscriptions over all viewers: 0 means a message is not even looked at.
    subscribed: AtomicUsize,
    /// Viewers connected: 0 means no time message is even made.
    connected: AtomicUsize,
    /// The last log time sent [ns since 1970], 0 before the first message.
    time_ns: AtomicU64,
    stop: AtomicBool,
    server_info: String,
}

/// A running live-view server.
pub struct LiveView {
    shared: Arc<Shared>,
    accept: Option<JoinHandle<()>>,
    port: u16,
}

/// Why the live view could not start or take a channel, for people.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveError(pub String);

impl std::fmt::Display for LiveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for LiveError {}

impl LiveView {
    /// Starts listening on `addr`; fails, saying what to do, when the port is taken.
    pub fn start(addr: &LiveAddr, run_name: &str) -> Result<LiveView, LiveError> {
        let listener = TcpListener::bind((addr.host.as_str(), addr.port)).map_err(|e| {
            LiveError(format!(
                "--live {addr}: cannot listen ({e}); pick another port or free this one"
            ))
        })?;
        listener
            .set_nonblocking(true)
            .map_err(|e| LiveError(format!("--live {addr}: {e}")))?;
        let port = listener.local_addr().map(|a| a.port()).unwrap_or(addr.port);
        let session = format!("{run_name}-{}", std::process::id());
        let server_info = json!({
            "op": "serverInfo",
            "name": format!("spacehil {run_name}"),
            "capabilities": ["time"],
            "supportedEncodings": [],
            "metadata": {},
            "sessionId": session,
        })
        .to_string();
        let shared = Arc::new(Shared {
            advertise: Mutex::new(json!({"op": "advertise", "channels": []})),
            channel_ids: Mutex::new(Vec::new()),
            viewers: Mutex::new(Vec::new()),
            subscribed: AtomicUsize::new(0),
            connected: AtomicUsize::new(0),
            time_ns: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            server_info,
        });
        let s = shared.clone();
        let accept = std::thread::Builder::new()
            .name("live-accept".into())
            .spawn(move || accept_loop(listener, s))
            .map_err(|e| LiveError(format!("live view: {e}")))?;
        Ok(LiveView {
            shared,
            accept: Some(accept),
            port,
        })
    }

    /// The port it listens on (the one asked for, or the one given for port 0).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Advertises a channel of the log under the log's channel id (before the run starts:
    /// viewers that connect later get every channel at once).
    pub fn add_channel(
        &mut self,
        id: u16,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Result<(), LiveError> {
        let schema = std::str::from_utf8(schema)
            .map_err(|_| LiveError(format!("live view: {topic}: the schema is not text")))?;
        let channel = json!({
            "id": id,
            "topic": topic,
            "encoding": message_encoding,
            "schemaName": schema_name,
            "schema": schema,
            "schemaEncoding": schema_encoding,
        });
        let mut adv = lock(&self.shared.advertise);
        adv["channels"]
            .as_array_mut()
            .expect("an array")
            .push(channel);
        lock(&self.shared.channel_ids).push(id);
        Ok(())
    }

    /// Offers one message to the viewers subscribed to its channel, after a time message
    /// to every viewer when its log time is later than the last one sent (log times never
    /// go back: the writer's order is tick by tick).
    pub fn log(&self, id: u16, log_time_ns: u64, data: &[u8]) {
        let new_time = self
            .shared
            .time_ns
            .fetch_max(log_time_ns, Ordering::Relaxed)
            < log_time_ns;
        if self.shared.connected.load(Ordering::Relaxed) == 0 {
            return;
        }
        let subscribed = self.shared.subscribed.load(Ordering::Relaxed) > 0;
        if !new_time && !subscribed {
            return;
        }
        for v in lock(&self.shared.viewers).iter() {
            if new_time {
                v.push(time_frame(log_time_ns));
            }
            let Some(&sub) = lock(&v.subscriptions).get(&id) else {
                continue;
            };
            let mut frame = Vec::with_capacity(13 + data.len());
            frame.push(0x01);
            frame.extend_from_slice(&sub.to_le_bytes());
            frame.extend_from_slice(&log_time_ns.to_le_bytes());
            frame.extend_from_slice(data);
            v.push(frame);
        }
    }

    /// How many viewers are connected.
    pub fn viewers(&self) -> usize {
        lock(&self.shared.viewers).len()
    }

    /// Waits until some viewer subscribed to a channel, at most `timeout`; whether one did.
    pub fn wait_for_viewer(&self, timeout: Duration) -> bool {
        let until = std::time::Instant::now() + timeout;
        while self.shared.subscribed.load(Ordering::Relaxed) == 0 {
            if std::time::Instant::now() >= until {
                return false;
            }
            std::thread::sleep(POLL);
        }
        true
    }
}

impl Drop for LiveView {
    /// Tells the viewers the channels are gone and closes their connections (each thread
    /// sends what it has queued first, bounded by its socket's write timeout).
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        for v in lock(&self.shared.viewers).iter() {
            v.ready.notify_one();
        }
        if let Some(a) = self.accept.take() {
            let _ = a.join();
        }
    }
}

/// The protocol's binary Time message: opcode 2, then the time [ns since 1970].
fn time_frame(t_ns: u64) -> Vec<u8> {
    let mut frame = Vec::with_capacity(9);
    frame.push(0x02);
    frame.extend_from_slice(&t_ns.to_le_bytes());
    frame
}

impl Viewer {
    /// Queues a frame, dropping the oldest when the viewer is a backlog behind.
    fn push(&self, frame: Vec<u8>) {
        let mut q = lock(&self.queue);
        if q.len() >= VIEWER_BACKLOG {
            q.pop_front();
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        q.push_back(frame);
        self.ready.notify_one();
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn accept_loop(listener: TcpListener, shared: Arc<Shared>) {
    let mut threads: Vec<JoinHandle<()>> = Vec::new();
    while !shared.stop.load(Ordering::Acquire) {
        match listener.accept() {
            Ok((stream, _)) => {
                threads.retain(|t| !t.is_finished());
                let s = shared.clone();
                if let Ok(t) = std::thread::Builder::new()
                    .name("live-viewer".into())
                    .spawn(move || serve_viewer(stream, &s))
                {
                    threads.push(t);
                }
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::sleep(POLL),
            Err(_) => std::thread::sleep(POLL),
        }
    }
    for t in threads {
        let _ = t.join();
    }
}

/// Picks our subprotocol from what the viewer offers; refuses a viewer that offers none.
fn choose_subprotocol(req: &Request, mut resp: Response) -> Result<Response, ErrorResponse> {
    let offered: Vec<String> = req
        .headers()
        .get_all("sec-websocket-protocol")
        .iter()
        .filter_map(|h| h.to_str().ok())
        .flat_map(|h| h.split(','))
        .map(|p| p.trim().to_string())
        .collect();
    match SUBPROTOCOLS
        .iter()
        .find(|p| offered.iter().any(|o| o == *p))
    {
        Some(p) => {
            resp.headers_mut().insert(
                "sec-websocket-protocol",
                p.parse().expect("a valid header value"),
            );
            Ok(resp)
        }
        None => {
            let mut e = ErrorResponse::new(Some(format!(
                "spacehil's live view speaks the subprotocols {}",
                SUBPROTOCOLS.join(", ")
            )));
            *e.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
            Err(e)
        }
    }
}

fn serve_viewer(stream: TcpStream, shared: &Shared) {
    let _ = stream.set_read_timeout(Some(HANDSHAKE_TIMEOUT));
    let _ = stream.set_write_timeout(Some(HANDSHAKE_TIMEOUT));
    let _ = stream.set_nodelay(true);
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE));
    let Ok(mut ws) = tungstenite::accept_hdr_with_config(stream, choose_subprotocol, Some(config))
    else {
        return;
    };
    let too_many = lock(&shared.viewers).len() >= MAX_VIEWERS;
    let hello = [
        shared.server_info.clone(),
        lock(&shared.advertise).to_string(),
    ];
    for text in hello {
        if ws.send(Message::text(text)).is_err() {
            return;
        }
    }
    if too_many {
        let _ = ws.send(status(2, &format!("at most {MAX_VIEWERS} viewers at once")));
        let _ = ws.close(None);
        let _ = ws.flush();
        return;
    }
    let viewer = Arc::new(Viewer {
        subscriptions: Mutex::new(BTreeMap::new()),
        queue: Mutex::new(VecDeque::new()),
        ready: Condvar::new(),
        dropped: AtomicU64::new(0),
    });
    // The run's time so far, so that a viewer joining late starts where the run is.
    let now = shared.time_ns.load(Ordering::Relaxed);
    if now > 0 {
        viewer.push(time_frame(now));
    }
    lock(&shared.viewers).push(viewer.clone());
    shared.connected.fetch_add(1, Ordering::Relaxed);
    if ws.get_ref().set_nonblocking(true).is_ok() {
        pump(&mut ws, &viewer, shared);
    }
    let n = lock(&viewer.subscriptions).len();
    shared.subscribed.fetch_sub(n, Ordering::Relaxed);
    lock(&shared.viewers).retain(|v| !Arc::ptr_eq(v, &viewer));
    shared.connected.fetch_sub(1, Ordering::Relaxed);
}

fn status(level: u8, message: &str) -> Message {
    Message::text(json!({"op": "status", "level": level, "message": message}).to_string())
}

fn would_block(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(io) if io.kind() == ErrorKind::WouldBlock)
}

/// Reads the viewer's requests and writes its queue until it leaves or the run ends.
fn pump(ws: &mut WebSocket<TcpStream>, viewer: &Viewer, shared: &Shared) {
    let mut flushed = true;
    loop {
        loop {
            match ws.read() {
                Ok(Message::Text(t)) => {
                    if let Some(reply) = handle_request(t.as_str(), viewer, shared) {
                        if ws.write(reply).is_err() {
                            return;
                        }
                    }
                }
                Ok(Message::Close(_)) => return,
                Ok(_) => {}
                Err(e) if would_block(&e) => break,
                Err(_) => return,
            }
        }
        if shared.stop.load(Ordering::Acquire) {
            finish(ws, viewer, shared);
            return;
        }
        if flushed {
            let batch: Vec<Vec<u8>> = lock(&viewer.queue).drain(..).collect();
            for frame in batch {
                match ws.write(Message::binary(frame)) {
                    Ok(()) => {}
                    Err(e) if would_block(&e) => {}
                    Err(_) => return,
                }
            }
        }
        match ws.flush() {
            Ok(()) => flushed = true,
            Err(e) if would_block(&e) => flushed = false,
            Err(_) => return,
        }
        let q = lock(&viewer.queue);
        if q.is_empty() || !flushed {
            let _ = viewer.ready.wait_timeout(q, POLL);
        }
    }
}

/// The run is over: what is queued, then the channels' end, then the close.
fn finish(ws: &mut WebSocket<TcpStream>, viewer: &Viewer, shared: &Shared) {
    let _ = ws.get_ref().set_nonblocking(false);
    let _ = ws.get_ref().set_write_timeout(Some(Duration::from_secs(1)));
    let batch: Vec<Vec<u8>> = lock(&viewer.queue).drain(..).collect();
    for frame in batch {
        if ws.write(Message::binary(frame)).is_err() {
            return;
        }
    }
    let ids = lock(&shared.channel_ids).clone();
    let _ = ws.write(Message::text(
        json!({"op": "unadvertise", "channelIds": ids}).to_string(),
    ));
    let dropped = viewer.dropped.load(Ordering::Relaxed);
    if dropped > 0 {
        let _ = ws.write(status(
            1,
            &format!("this viewer fell behind: {dropped} messages were dropped for it (the log has them all)"),
        ));
    }
    let _ = ws.close(None);
    let _ = ws.flush();
}

/// One request of the viewer: subscribe or unsubscribe; anything else gets a status.
fn handle_request(text: &str, viewer: &Viewer, shared: &Shared) -> Option<Message> {
    let Ok(v) = serde_json::from_str::<Value>(text) else {
        return Some(status(2, "not a JSON request"));
    };
    let known = lock(&shared.channel_ids).clone();
    match v["op"].as_str() {
        Some("subscribe") => {
            let mut subs = lock(&viewer.subscriptions);
            for s in v["subscriptions"].as_array().into_iter().flatten() {
                let (Some(id), Some(ch)) = (s["id"].as_u64(), s["channelId"].as_u64()) else {
                    return Some(status(2, "subscribe: expected {id, channelId} numbers"));
                };
                let Some(ch) = u16::try_from(ch).ok().filter(|c| known.contains(c)) else {
                    return Some(status(2, &format!("subscribe: no channel {ch}")));
                };
                let Ok(id) = u32::try_from(id) else {
                    return Some(status(2, "subscribe: the id must fit 32 bits"));
                };
                if subs.insert(ch, id).is_none() {
                    shared.subscribed.fetch_add(1, Ordering::Relaxed);
                }
            }
            None
        }
        Some("unsubscribe") => {
            let mut subs = lock(&viewer.subscriptions);
            for id in v["subscriptionIds"].as_array().into_iter().flatten() {
                let before = subs.len();
                subs.retain(|_, s| Some(*s as u64) != id.as_u64());
                shared
                    .subscribed
                    .fetch_sub(before - subs.len(), Ordering::Relaxed);
            }
            None
        }
        Some(op) => Some(status(
            1,
            &format!("{op}: not offered by spacehil's live view (it only streams)"),
        )),
        None => Some(status(2, "a request without \"op\"")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_parsed_and_checked() {
        let a: LiveAddr = "8765".parse().unwrap();
        assert_eq!((a.host.as_str(), a.port), ("127.0.0.1", 8765));
        let a: LiveAddr = "0.0.0.0:9000".parse().unwrap();
        assert_eq!((a.host.as_str(), a.port), ("0.0.0.0", 9000));
        let a: LiveAddr = "[::1]:9000".parse().unwrap();
        assert_eq!((a.host.as_str(), a.port), ("::1", 9000));
        assert_eq!(a.to_string(), "[::1]:9000");
        for bad in ["", "x", "70000", "host:1", ":1", "1.2.3.4:", "a b:1"] {
            assert!(bad.parse::<LiveAddr>().is_err(), "{bad:?}");
        }
    }
}
