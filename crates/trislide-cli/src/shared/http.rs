//! A small HTTP/1.1 server on the standard library's sockets, for the page and API of
//! [`crate::shared::web`]: one thread per connection, the request's head parsed by `httparse`
//! (hyper's parser), its body read to its `Content-Length`, keep-alive, and a connection
//! handed over whole to a WebSocket (`tungstenite`) after a `101` answer.
//!
//! The server admits at most [`Limits::per_client`] connections open from one client address
//! (the next is answered `429` and closed) and [`Limits::connections`] in all (`503`), so that
//! one client cannot hold it. Heads over [`Limits::head`] bytes or
//! [`MAX_HEADERS`] headers are refused (`431`), bodies over [`Limits::body`] bytes (`413`),
//! bodies without a length (`411`: chunked request bodies are not taken), and a client silent
//! for [`Limits::idle`] is closed. Every refusal is a JSON `{"error": ...}`, as the API's own;
//! beyond [`REFUSING`] refusals under way at once, a further connection is closed unanswered.

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::{self, Read, Write};
use std::net::{IpAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

/// Most headers a request may have.
pub const MAX_HEADERS: usize = 64;

/// What the server admits.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Largest request body, bytes.
    pub body: usize,
    /// Largest request head (request line and headers), bytes.
    pub head: usize,
    /// Most connections open from one client address.
    pub per_client: usize,
    /// Most connections open in all.
    pub connections: usize,
    /// How long a connection may stay silent (between requests, or within one).
    pub idle: Duration,
}

/// One request: its method, its path (without the query), its headers and its body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// `GET`, `POST`, ...
    pub method: String,
    /// The path, without `?` and the query after it.
    pub path: String,
    /// Headers, names as sent.
    pub headers: Vec<(String, String)>,
    /// The body, as many bytes as `Content-Length` said.
    pub body: Vec<u8>,
}

impl Request {
    /// A header's value (the first of that name, its case ignored).
    #[must_use]
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// An answer: status, headers (besides `Content-Length` and `Connection`), body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Response {
    /// The status code.
    pub status: u16,
    /// Headers to send, `(name, value)`.
    pub headers: Vec<(&'static str, Cow<'static, str>)>,
    /// The body.
    pub body: Cow<'static, [u8]>,
}

impl Response {
    /// A JSON answer.
    #[must_use]
    pub fn json(status: u16, value: &serde_json::Value) -> Self {
        Self {
            status,
            headers: vec![("Content-Type", "application/json".into())],
            body: Cow::Owned(value.to_string().into_bytes()),
        }
    }

    /// A refusal: `{"error": message}`.
    #[must_use]
    pub fn error(status: u16, message: impl Into<String>) -> Self {
        Self::json(status, &serde_json::json!({"error": message.into()}))
    }
}

/// What a connection does with a stream handed over after a `101` answer, and the bytes the
/// client sent beyond the request's head.
pub type Upgraded = Box<dyn FnOnce(TcpStream, Vec<u8>) + Send>;

/// What the application makes of a request.
pub enum Handled {
    /// Answer it; the connection stays open for the next one.
    Reply(Response),
    /// Answer it (a `101 Switching Protocols`) and hand the connection over.
    Upgrade(Response, Upgraded),
}

/// The application: a request in, an answer out.
pub type Handler = dyn Fn(&Request) -> Handled + Send + Sync;

/// Connections open, by client address.
#[derive(Default)]
struct Open {
    by_client: HashMap<IpAddr, usize>,
    all: usize,
}

/// Holds one connection's place among the open ones for as long as it lives.
struct Admitted {
    open: Arc<Mutex<Open>>,
    client: IpAddr,
}

impl Drop for Admitted {
    fn drop(&mut self) {
        let mut open = self.open.lock().unwrap_or_else(PoisonError::into_inner);
        open.all -= 1;
        if let Some(n) = open.by_client.get_mut(&self.client) {
            *n -= 1;
            if *n == 0 {
                open.by_client.remove(&self.client);
            }
        }
    }
}

/// A place for a connection from `client`, or the refusal to send it.
fn admit(open: &Arc<Mutex<Open>>, client: IpAddr, limits: &Limits) -> Result<Admitted, Response> {
    let mut state = open.lock().unwrap_or_else(PoisonError::into_inner);
    let n = state.by_client.get(&client).copied().unwrap_or(0);
    if n >= limits.per_client {
        return Err(Response::error(
            429,
            format!(
                "more than {} connections (requests in flight) open from {client}",
                limits.per_client
            ),
        ));
    }
    if state.all >= limits.connections {
        return Err(Response::error(
            503,
            format!("{} connections are open already", limits.connections),
        ));
    }
    state.all += 1;
    *state.by_client.entry(client).or_default() += 1;
    Ok(Admitted {
        open: open.clone(),
        client,
    })
}

/// Most refusals (429, 503) answered at once, each on a thread for at most about two seconds.
pub const REFUSING: usize = 64;

/// One of at most so many things under way at once (refusals here, the live pages in
/// `shared::web`), counted for as long as it lives.
pub struct Slot(Arc<AtomicUsize>);

impl Slot {
    /// A place among at most `most` counted by `count`, or none when they are all taken.
    #[must_use]
    pub fn take(count: &Arc<AtomicUsize>, most: usize) -> Option<Self> {
        if count.fetch_add(1, Ordering::SeqCst) >= most {
            count.fetch_sub(1, Ordering::SeqCst);
            return None;
        }
        Some(Self(count.clone()))
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Serves `handler` on `listener` until the process ends: a thread for each connection.
///
/// # Errors
/// When the listener itself fails.
pub fn serve(listener: TcpListener, limits: Limits, handler: Arc<Handler>) -> io::Result<()> {
    let open = Arc::new(Mutex::new(Open::default()));
    let refusing = Arc::new(AtomicUsize::new(0));
    for stream in listener.incoming() {
        let Ok(stream) = stream else {
            // A connection that went before it was accepted, or out of descriptors for a
            // moment: the next one is taken.
            std::thread::sleep(Duration::from_millis(1));
            continue;
        };
        let Ok(peer) = stream.peer_addr() else {
            continue;
        };
        match admit(&open, peer.ip(), &limits) {
            Ok(place) => {
                let handler = handler.clone();
                // Where the system refuses the thread, the stream goes with the closure and
                // the client sees its connection closed.
                let _ = std::thread::Builder::new()
                    .name("trislide-http".into())
                    .spawn(move || {
                        let _place = place;
                        connection(stream, &limits, &*handler);
                    });
            }
            Err(refusal) => {
                // Its request read (for a second at most) before the refusal is sent, so that
                // the client reads the answer rather than a reset; beyond REFUSING refusals
                // under way, a connection is closed unanswered (a flood gets no threads).
                let Some(slot) = Slot::take(&refusing, REFUSING) else {
                    continue;
                };
                let _ = std::thread::Builder::new()
                    .name("trislide-http-refusal".into())
                    .spawn(move || {
                        let _slot = slot;
                        let mut stream = stream;
                        let short = Limits {
                            idle: Duration::from_secs(1),
                            ..limits
                        };
                        let _ = stream.set_read_timeout(Some(short.idle));
                        let _ = stream.set_write_timeout(Some(short.idle));
                        let unread = match read_request(&mut stream, &mut Vec::new(), &short) {
                            Err(ReadError::Refused(_, unread)) => unread,
                            _ => 0,
                        };
                        refuse_and_close(&mut stream, &refusal, unread);
                    });
            }
        }
    }
    Ok(())
}

/// Why a request could not be read.
enum ReadError {
    /// The client closed the connection or went silent before a request began: nothing to
    /// answer.
    Closed,
    /// A request the server refuses (its answer), after which the connection closes.
    Refused(Response, usize),
}

/// One connection: requests read and answered in turn until either side closes it.
fn connection(mut stream: TcpStream, limits: &Limits, handler: &Handler) {
    let _ = stream.set_read_timeout(Some(limits.idle));
    let _ = stream.set_write_timeout(Some(limits.idle));
    let _ = stream.set_nodelay(true);
    // Bytes read beyond the last request (a pipelined next request, or a WebSocket's first
    // frames).
    let mut buffer: Vec<u8> = Vec::new();
    loop {
        let (request, keep_alive) = match read_request(&mut stream, &mut buffer, limits) {
            Ok(r) => r,
            Err(ReadError::Closed) => return,
            Err(ReadError::Refused(answer, unread)) => {
                refuse_and_close(&mut stream, &answer, unread);
                return;
            }
        };
        let head_only = request.method == "HEAD";
        match handler(&request) {
            Handled::Reply(answer) => {
                if write_response(&mut stream, &answer, keep_alive, head_only).is_err()
                    || !keep_alive
                {
                    return;
                }
            }
            Handled::Upgrade(answer, then) => {
                if write_response(&mut stream, &answer, true, false).is_ok() {
                    then(stream, buffer);
                }
                return;
            }
        }
    }
}

/// Sends a refusal, then reads the refused request's body (up to `unread` bytes, at most 16
/// MiB, for at most a second) before the connection closes, so that the client, still
/// sending, reads the answer rather than a reset.
fn refuse_and_close(stream: &mut TcpStream, refusal: &Response, unread: usize) {
    let _ = write_response(stream, refusal, false, false);
    let _ = stream.shutdown(std::net::Shutdown::Write);
    let _ = stream.set_read_timeout(Some(Duration::from_secs(1)));
    let mut left = unread.min(16 << 20);
    let mut sink = [0_u8; 8192];
    while left > 0 {
        match stream.read(&mut sink[..left.min(8192)]) {
            Ok(0) | Err(_) => return,
            Ok(n) => left -= n,
        }
    }
}

/// Reads one request: its head (from `buffer`, then the stream), then its body. Says whether
/// the connection stays open after it.
fn read_request(
    stream: &mut TcpStream,
    buffer: &mut Vec<u8>,
    limits: &Limits,
) -> Result<(Request, bool), ReadError> {
    let refuse =
        |status: u16, message: String| ReadError::Refused(Response::error(status, message), 0);
    let too_long = || refuse(431, format!("a request head over {} bytes", limits.head));
    // The head.
    let mut chunk = [0_u8; 8192];
    let (head_length, method, path, version, headers) = loop {
        let mut slots = [httparse::EMPTY_HEADER; MAX_HEADERS];
        let mut parsed = httparse::Request::new(&mut slots);
        match parsed.parse(buffer) {
            Ok(httparse::Status::Complete(n)) if n > limits.head => return Err(too_long()),
            Ok(httparse::Status::Complete(n)) => {
                let headers: Vec<(String, String)> = parsed
                    .headers
                    .iter()
                    .map(|h| {
                        (
                            h.name.to_owned(),
                            String::from_utf8_lossy(h.value).trim().to_owned(),
                        )
                    })
                    .collect();
                break (
                    n,
                    parsed.method.unwrap_or("").to_owned(),
                    parsed.path.unwrap_or("/").to_owned(),
                    parsed.version.unwrap_or(1),
                    headers,
                );
            }
            Ok(httparse::Status::Partial) => {}
            Err(httparse::Error::TooManyHeaders) => {
                return Err(refuse(431, format!("more than {MAX_HEADERS} headers")));
            }
            Err(e) => return Err(refuse(400, format!("not an HTTP/1.1 request: {e}"))),
        }
        if buffer.len() > limits.head {
            return Err(too_long());
        }
        match stream.read(&mut chunk) {
            Ok(0) | Err(_) if buffer.is_empty() => return Err(ReadError::Closed),
            Ok(0) => return Err(refuse(400, "the request ended within its head".into())),
            Ok(n) => buffer.extend_from_slice(&chunk[..n]),
            Err(e) => return Err(refuse(408, format!("the request's head did not come: {e}"))),
        }
    };
    buffer.drain(..head_length);
    let mut request = Request {
        method,
        path: path.split('?').next().unwrap_or("/").to_owned(),
        headers,
        body: Vec::new(),
    };
    let connection = request.header("Connection").map(str::to_ascii_lowercase);
    let keep_alive = match (version, connection.as_deref()) {
        (_, Some(c)) if c.split(',').any(|t| t.trim() == "close") => false,
        (0, Some(c)) => c.split(',').any(|t| t.trim() == "keep-alive"),
        (0, None) => false,
        _ => true,
    };
    // The body.
    if request.header("Transfer-Encoding").is_some() {
        return Err(refuse(
            411,
            "a chunked request body is not taken: send its Content-Length".into(),
        ));
    }
    let length = match request.header("Content-Length") {
        None => 0,
        Some(text) => text
            .parse::<usize>()
            .map_err(|_| refuse(400, format!("Content-Length '{text}' is not a length")))?,
    };
    if length > limits.body {
        return Err(ReadError::Refused(
            Response::error(
                413,
                format!(
                    "a request body of {length} bytes is over the limit of {} bytes",
                    limits.body
                ),
            ),
            length.saturating_sub(buffer.len()),
        ));
    }
    if length > 0
        && request
            .header("Expect")
            .is_some_and(|e| e.eq_ignore_ascii_case("100-continue"))
        && buffer.len() < length
    {
        let _ = stream.write_all(b"HTTP/1.1 100 Continue\r\n\r\n");
    }
    while buffer.len() < length {
        match stream.read(&mut chunk) {
            Ok(0) => return Err(ReadError::Closed),
            Ok(n) => buffer.extend_from_slice(&chunk[..n]),
            Err(e) => {
                return Err(refuse(
                    408,
                    format!(
                        "the request's body stopped at {} of {length} bytes: {e}",
                        buffer.len()
                    ),
                ));
            }
        }
    }
    request.body = buffer.drain(..length).collect();
    Ok((request, keep_alive))
}

/// The reason phrase of a status code the server sends.
fn reason(status: u16) -> &'static str {
    match status {
        101 => "Switching Protocols",
        200 => "OK",
        400 => "Bad Request",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        411 => "Length Required",
        413 => "Content Too Large",
        415 => "Unsupported Media Type",
        422 => "Unprocessable Content",
        429 => "Too Many Requests",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "",
    }
}

/// Writes an answer: its status line, headers, `Content-Length` (not for a `101`),
/// `Connection`, and its body (not for a `HEAD` request).
fn write_response(
    stream: &mut TcpStream,
    answer: &Response,
    keep_alive: bool,
    head_only: bool,
) -> io::Result<()> {
    use std::fmt::Write as _;
    let mut head = format!("HTTP/1.1 {} {}\r\n", answer.status, reason(answer.status));
    for (name, value) in &answer.headers {
        let _ = write!(head, "{name}: {value}\r\n");
    }
    if answer.status != 101 {
        let _ = write!(head, "Content-Length: {}\r\n", answer.body.len());
        head.push_str(if keep_alive {
            "Connection: keep-alive\r\n"
        } else {
            "Connection: close\r\n"
        });
    }
    head.push_str("\r\n");
    // Head and body in one write: one segment for a small answer, not two.
    let mut bytes = head.into_bytes();
    if !head_only && answer.status != 101 {
        bytes.extend_from_slice(&answer.body);
    }
    stream.write_all(&bytes)?;
    stream.flush()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    fn start(limits: Limits) -> std::net::SocketAddr {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let address = listener.local_addr().unwrap();
        let echo: Arc<Handler> = Arc::new(|request: &Request| {
            Handled::Reply(Response::json(
                200,
                &serde_json::json!({
                    "method": request.method,
                    "path": request.path,
                    "body": String::from_utf8_lossy(&request.body),
                }),
            ))
        });
        std::thread::spawn(move || serve(listener, limits, echo));
        address
    }

    fn limits() -> Limits {
        Limits {
            body: 64,
            head: 1024,
            per_client: 4,
            connections: 100,
            idle: Duration::from_secs(5),
        }
    }

    /// Everything the server writes until it closes.
    fn exchange(address: std::net::SocketAddr, bytes: &[u8]) -> String {
        let mut stream = TcpStream::connect(address).unwrap();
        stream.write_all(bytes).unwrap();
        let mut answer = Vec::new();
        let _ = stream.read_to_end(&mut answer);
        String::from_utf8_lossy(&answer).into_owned()
    }

    #[test]
    fn requests_on_one_connection_are_answered_in_turn_and_it_closes_when_asked() {
        let address = start(limits());
        let answer = exchange(
            address,
            b"POST /a?x=1 HTTP/1.1\r\nContent-Length: 3\r\n\r\nabcGET /b HTTP/1.1\r\nConnection: close\r\n\r\n",
        );
        let parts: Vec<&str> = answer.split("HTTP/1.1 200 OK\r\n").collect();
        assert_eq!(parts.len(), 3, "{answer}");
        assert!(parts[1].contains("Connection: keep-alive"), "{answer}");
        assert!(parts[1].contains(r#""path":"/a""#) && parts[1].contains(r#""body":"abc""#));
        assert!(parts[2].contains("Connection: close") && parts[2].contains(r#""path":"/b""#));
        // HTTP/1.0 closes by default; HEAD gets the head without the body.
        let answer = exchange(address, b"HEAD /c HTTP/1.0\r\n\r\n");
        assert!(answer.starts_with("HTTP/1.1 200 OK\r\n"), "{answer}");
        assert!(answer.ends_with("\r\n\r\n"), "{answer}");
        assert!(answer.contains("Content-Length: "), "{answer}");
    }

    #[test]
    fn bad_requests_are_refused_with_json_and_the_server_goes_on() {
        let address = start(limits());
        for (bytes, status) in [
            (&b"POST / HTTP/1.1\r\nContent-Length: 65\r\n\r\n"[..], "413"),
            (
                b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n",
                "411",
            ),
            (b"POST / HTTP/1.1\r\nContent-Length: x\r\n\r\n", "400"),
            (b"\x00\x01 nonsense\r\n\r\n", "400"),
        ] {
            let answer = exchange(address, bytes);
            assert!(
                answer.starts_with(&format!("HTTP/1.1 {status} ")),
                "{answer}"
            );
            let body = answer.split("\r\n\r\n").nth(1).unwrap();
            let value: serde_json::Value = serde_json::from_str(body).unwrap();
            assert!(value["error"].is_string(), "{answer}");
        }
        let long = format!("GET /{} HTTP/1.1\r\n\r\n", "a".repeat(2000));
        assert!(exchange(address, long.as_bytes()).starts_with("HTTP/1.1 431 "));
        let many: String = (0..70).map(|k| format!("X-{k}: 1\r\n")).collect();
        let answer = exchange(address, format!("GET / HTTP/1.1\r\n{many}\r\n").as_bytes());
        assert!(answer.starts_with("HTTP/1.1 431 "), "{answer}");
        let answer = exchange(address, b"GET /ok HTTP/1.1\r\nConnection: close\r\n\r\n");
        assert!(answer.starts_with("HTTP/1.1 200 OK"), "{answer}");
    }

    /// `n` connections from this address, each a request whose body is left hanging, read
    /// by the server.
    fn hold(address: std::net::SocketAddr, n: usize) -> Vec<TcpStream> {
        let held = (0..n)
            .map(|_| {
                let mut s = TcpStream::connect(address).unwrap();
                s.write_all(b"POST / HTTP/1.1\r\nContent-Length: 10\r\n\r\n{")
                    .unwrap();
                s
            })
            .collect();
        std::thread::sleep(Duration::from_millis(200));
        held
    }

    #[test]
    fn a_client_past_its_connections_is_refused_until_one_closes() {
        let address = start(limits());
        let held = hold(address, 4);
        let answer = exchange(address, b"GET / HTTP/1.1\r\n\r\n");
        assert!(answer.starts_with("HTTP/1.1 429 "), "{answer}");
        drop(held);
        std::thread::sleep(Duration::from_millis(200));
        let answer = exchange(address, b"GET / HTTP/1.1\r\nConnection: close\r\n\r\n");
        assert!(answer.starts_with("HTTP/1.1 200 "), "{answer}");
    }

    #[test]
    fn a_flood_past_the_limit_gets_at_most_refusing_answers_and_no_more_threads() {
        let address = start(limits());
        let held = hold(address, 4);
        // Silent connections: each refusal waits a second for its request.
        let flood: Vec<TcpStream> = (0..REFUSING + 20)
            .map(|_| TcpStream::connect(address).unwrap())
            .collect();
        let answered = flood
            .into_iter()
            .filter(|s| {
                let mut s = s.try_clone().unwrap();
                s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
                let mut answer = String::new();
                let _ = s.read_to_string(&mut answer);
                answer.starts_with("HTTP/1.1 429 ")
            })
            .count();
        assert!(
            (1..=REFUSING).contains(&answered),
            "{answered} refusals answered"
        );
        drop(held);
        std::thread::sleep(Duration::from_millis(200));
        let answer = exchange(address, b"GET / HTTP/1.1\r\nConnection: close\r\n\r\n");
        assert!(answer.starts_with("HTTP/1.1 200 "), "{answer}");
    }

    #[test]
    fn expect_continue_is_answered_before_the_body() {
        let address = start(limits());
        let mut stream = TcpStream::connect(address).unwrap();
        stream
            .write_all(b"POST / HTTP/1.1\r\nContent-Length: 2\r\nExpect: 100-continue\r\nConnection: close\r\n\r\n")
            .unwrap();
        let mut first = [0_u8; 25];
        stream.read_exact(&mut first).unwrap();
        assert_eq!(&first, b"HTTP/1.1 100 Continue\r\n\r\n");
        stream.write_all(b"hi").unwrap();
        let mut rest = String::new();
        let _ = stream.read_to_string(&mut rest);
        assert!(
            rest.starts_with("HTTP/1.1 200 ") && rest.contains(r#""body":"hi""#),
            "{rest}"
        );
    }
}
