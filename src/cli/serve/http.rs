//! A small HTTP/1.1 server on the standard library, for `asad serve`: one
//! thread per connection (at most [`MAX_CONNECTIONS`] at once; more get a
//! 503), keep-alive, `Content-Length` bodies only (no `Transfer-Encoding`),
//! each answer written in one piece.
//!
//! Why not tiny_http (which served the page before): it hands each request
//! from the connection's thread to an answering thread over a channel, a
//! second wake-up per request, and its pool could leave a connection
//! accepted in a burst queued for seconds (docs/benchmarks.md). A thread of
//! its own per connection has neither, and needs no crate.

use std::io::{Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

/// Connections served at once; the next one gets a 503 and is closed.
pub const MAX_CONNECTIONS: usize = 256;
/// The most a request's line and headers may take (431 beyond).
const MAX_HEAD: usize = 1 << 20;
/// How often a waiting thread looks at the stop flag.
const POLL: Duration = Duration::from_millis(250);
/// An idle keep-alive connection is closed after this many [`POLL`]s (60 s).
const IDLE_POLLS: u32 = 240;

/// One request: its method, target (path and query, as sent) and body.
pub struct Request {
    pub method: String,
    pub target: String,
    pub body: Vec<u8>,
}

/// An answer: status, content type, cache policy and body.
pub struct Response {
    pub status: u16,
    pub content_type: &'static str,
    pub cache: &'static str,
    pub body: Vec<u8>,
    /// The methods the path takes, sent as `Allow` (a 405 must say them).
    pub allow: Option<&'static str>,
}

/// What a handler did with a request.
pub enum Handled {
    /// Answer this; the connection stays open for the next request.
    Respond(Response),
    /// The handler wrote to the connection itself (an event stream); it is
    /// closed afterwards.
    Streamed,
}

/// A refusal made before the handler saw the request.
fn error(status: u16, message: &str) -> Response {
    let body = serde_json::json!({"error": message, "status": status});
    Response {
        status,
        content_type: "application/json",
        cache: "no-store",
        body: serde_json::to_vec(&body).expect("JSON values serialise"),
        allow: None,
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        100 => "Continue",
        200 => "OK",
        400 => "Bad Request",
        404 => "Not Found",
        405 => "Method Not Allowed",
        409 => "Conflict",
        411 => "Length Required",
        413 => "Payload Too Large",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    }
}

/// Writes `r` in one piece (with `Connection: close` unless `keep`).
pub fn write_response(out: &mut TcpStream, r: &Response, keep: bool) -> std::io::Result<()> {
    write_parts(out, r, keep, true)
}

/// `r` with its body (`false`: only its status and headers, the answer
/// to a HEAD request, whose Content-Length is still the body's).
fn write_parts(out: &mut TcpStream, r: &Response, keep: bool, with_body: bool) -> std::io::Result<()> {
    let mut head = String::with_capacity(160);
    head.push_str("HTTP/1.1 ");
    head.push_str(&r.status.to_string());
    head.push(' ');
    head.push_str(reason(r.status));
    head.push_str("\r\nContent-Type: ");
    head.push_str(r.content_type);
    head.push_str("\r\nCache-Control: ");
    head.push_str(r.cache);
    if let Some(allow) = r.allow {
        head.push_str("\r\nAllow: ");
        head.push_str(allow);
    }
    head.push_str("\r\nContent-Length: ");
    head.push_str(&r.body.len().to_string());
    head.push_str(if keep {
        "\r\n\r\n"
    } else {
        "\r\nConnection: close\r\n\r\n"
    });
    let mut all = Vec::with_capacity(head.len() + r.body.len());
    all.extend_from_slice(head.as_bytes());
    if with_body {
        all.extend_from_slice(&r.body);
    }
    out.write_all(&all)
}

/// Accepts connections until `stop`, each on a thread of its own in
/// `scope`, answered by `handle`.
pub fn serve<'scope, 'env, H>(
    scope: &'scope std::thread::Scope<'scope, 'env>,
    listener: &TcpListener,
    stop: &'env AtomicBool,
    open: &'env AtomicUsize,
    max_body: usize,
    handle: &'env H,
) where
    H: Fn(Request, &mut TcpStream) -> Handled + Sync,
{
    use std::os::fd::AsRawFd as _;
    while !stop.load(Ordering::SeqCst) {
        let mut fds = libc::pollfd {
            fd: listener.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one pollfd, for the listener's own open descriptor.
        let ready = unsafe { libc::poll(&mut fds, 1, POLL.as_millis() as libc::c_int) };
        if ready <= 0 {
            continue;
        }
        let Ok((mut conn, _)) = listener.accept() else {
            // A client that went away, no descriptors left: go on.
            std::thread::sleep(Duration::from_millis(10));
            continue;
        };
        if open.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            open.fetch_sub(1, Ordering::SeqCst);
            let msg = format!("{MAX_CONNECTIONS} connections are open already");
            let _ = write_response(&mut conn, &error(503, &msg), false);
            continue;
        }
        scope.spawn(move || {
            connection(conn, stop, max_body, handle);
            open.fetch_sub(1, Ordering::SeqCst);
        });
    }
}

/// Waits `wait` for the client of an event stream to go away; returns
/// whether it did: it closed the connection (or shut down its sending side:
/// a stream takes no more requests), or the connection failed. Anything it
/// sends meanwhile is read and dropped. The wait sleeps in `poll`, which
/// wakes the moment the client closes, so a stream's slot is free at once
/// rather than at its next write.
pub fn gone_within(conn: &mut TcpStream, wait: Duration) -> bool {
    use std::os::fd::AsRawFd as _;
    let deadline = std::time::Instant::now() + wait;
    let mut tmp = [0u8; 1024];
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return false;
        }
        let mut fds = libc::pollfd {
            fd: conn.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // Rounded up, so that a wait under a millisecond is no busy loop.
        let ms = left.as_millis().clamp(1, i32::MAX as u128) as libc::c_int;
        // SAFETY: one pollfd, for the connection's own open descriptor.
        let ready = unsafe { libc::poll(&mut fds, 1, ms) };
        if ready < 0 {
            if std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return false;
        }
        if ready == 0 {
            return false;
        }
        if fds.revents & (libc::POLLERR | libc::POLLHUP | libc::POLLNVAL) != 0 {
            return true;
        }
        match conn.read(&mut tmp) {
            Ok(0) => return true,
            Ok(_) => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) => {}
            Err(_) => return true,
        }
    }
}

/// The head of a request, parsed.
struct Head {
    method: String,
    target: String,
    length: usize,
    keep: bool,
    expect_continue: bool,
    /// A `Transfer-Encoding` header's value: no such body is taken.
    transfer_encoding: Option<String>,
}

/// Headers a request may have; more is a 431.
const MAX_HEADERS: usize = 64;

/// What parsing the bytes received so far found.
enum Parsed {
    /// The head, and its length in bytes (the body follows).
    Head(Head, usize),
    /// The head has not all arrived yet.
    Partial,
    /// Not an HTTP/1.x request, or too many headers: the status to answer
    /// and a message saying why.
    Bad(u16, String),
}

/// Parses the request line and headers at the front of `buf` (httparse).
fn parse_head(buf: &[u8]) -> Parsed {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut req = httparse::Request::new(&mut headers);
    let len = match req.parse(buf) {
        Ok(httparse::Status::Complete(len)) => len,
        Ok(httparse::Status::Partial) => return Parsed::Partial,
        Err(httparse::Error::TooManyHeaders) => {
            return Parsed::Bad(431, format!("more than {MAX_HEADERS} headers"));
        }
        Err(e) => return Parsed::Bad(400, format!("not an HTTP/1.1 request: {e}")),
    };
    let (Some(method), Some(target), Some(version)) = (req.method, req.path, req.version) else {
        return Parsed::Bad(400, "not an HTTP/1.1 request".to_string());
    };
    if !target.starts_with('/') {
        return Parsed::Bad(400, format!("request target {target:?} is not a path"));
    }
    let mut h = Head {
        method: method.to_string(),
        target: target.to_string(),
        length: 0,
        keep: version == 1,
        expect_continue: false,
        transfer_encoding: None,
    };
    let mut length: Option<usize> = None;
    for header in req.headers.iter() {
        let value = String::from_utf8_lossy(header.value);
        let value = value.trim();
        if header.name.eq_ignore_ascii_case("content-length") {
            match value.parse() {
                // Two lengths that differ leave the end of the body unknown:
                // taking either would read the rest as a request of its own
                // (request smuggling), so it is an error that closes the
                // connection (RFC 9112 section 6.3). The same value twice
                // is harmless.
                Ok(n) if length.is_some_and(|l| l != n) => {
                    return Parsed::Bad(
                        400,
                        format!(
                            "conflicting Content-Length headers: {} and {n}",
                            length.unwrap_or_default()
                        ),
                    );
                }
                Ok(n) => length = Some(n),
                Err(_) => return Parsed::Bad(400, format!("Content-Length {value:?} is not a number")),
            }
        } else if header.name.eq_ignore_ascii_case("connection") {
            if value.eq_ignore_ascii_case("close") {
                h.keep = false;
            } else if value.eq_ignore_ascii_case("keep-alive") {
                h.keep = true;
            }
        } else if header.name.eq_ignore_ascii_case("expect") {
            h.expect_continue = value.eq_ignore_ascii_case("100-continue");
        } else if header.name.eq_ignore_ascii_case("transfer-encoding") {
            h.transfer_encoding = Some(value.chars().take(100).collect());
        }
    }
    h.length = length.unwrap_or(0);
    Parsed::Head(h, len)
}

/// Reads more bytes into `buf`; `None`: closed, failed, or stopped.
fn fill(conn: &mut TcpStream, buf: &mut Vec<u8>, stop: &AtomicBool, idle_ok: bool) -> Option<()> {
    let mut tmp = [0u8; 8192];
    let mut idle = 0;
    loop {
        match conn.read(&mut tmp) {
            Ok(0) => return None,
            Ok(n) => {
                buf.extend_from_slice(&tmp[..n]);
                return Some(());
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                idle += 1;
                if stop.load(Ordering::SeqCst) || idle > IDLE_POLLS || (!idle_ok && idle > 40) {
                    return None;
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return None,
        }
    }
}

/// Requests of one connection, one after another, until it closes.
fn connection<H>(mut conn: TcpStream, stop: &AtomicBool, max_body: usize, handle: &H)
where
    H: Fn(Request, &mut TcpStream) -> Handled,
{
    let _ = conn.set_nodelay(true);
    let _ = conn.set_read_timeout(Some(POLL));
    let _ = conn.set_write_timeout(Some(Duration::from_secs(10)));
    let mut buf: Vec<u8> = Vec::with_capacity(8192);
    loop {
        let (head, end) = loop {
            match parse_head(&buf) {
                Parsed::Head(head, len) => break (head, len),
                Parsed::Bad(status, msg) => {
                    let _ = write_response(&mut conn, &error(status, &msg), false);
                    return;
                }
                Parsed::Partial => {}
            }
            if buf.len() > MAX_HEAD {
                let msg = format!("request line and headers over {MAX_HEAD} bytes");
                let _ = write_response(&mut conn, &error(431, &msg), false);
                return;
            }
            let idle_ok = buf.is_empty();
            if fill(&mut conn, &mut buf, stop, idle_ok).is_none() {
                return;
            }
        };
        if let Some(te) = &head.transfer_encoding {
            let msg = format!(
                "request bodies with a Transfer-Encoding (here {te}) are not taken: send a Content-Length"
            );
            let _ = write_response(&mut conn, &error(411, &msg), false);
            return;
        }
        if head.length > max_body {
            let msg = format!("request body over {max_body} bytes");
            let _ = write_response(&mut conn, &error(413, &msg), false);
            return;
        }
        if head.expect_continue && head.length > 0 && buf.len() < end + head.length {
            let _ = conn.write_all(b"HTTP/1.1 100 Continue\r\n\r\n");
        }
        while buf.len() < end + head.length {
            if fill(&mut conn, &mut buf, stop, false).is_none() {
                return;
            }
        }
        let body = buf[end..end + head.length].to_vec();
        buf.drain(..end + head.length);
        // A response to HEAD has no body (a client reading one would take
        // it for the next response).
        let with_body = head.method != "HEAD";
        let req = Request {
            method: head.method,
            target: head.target,
            body,
        };
        match handle(req, &mut conn) {
            Handled::Respond(r) => {
                if write_parts(&mut conn, &r, head.keep, with_body).is_err() || !head.keep {
                    return;
                }
            }
            Handled::Streamed => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    /// Sends `raw` to [`connection`] over loopback, then closes the
    /// sending side; returns everything it answered and how many requests
    /// reached the handler.
    fn exchange(raw: &[u8]) -> (String, usize) {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let mut client = TcpStream::connect(listener.local_addr().unwrap()).unwrap();
        let (conn, _) = listener.accept().unwrap();
        let stop = AtomicBool::new(false);
        let seen = AtomicUsize::new(0);
        let handle = |_: Request, _: &mut TcpStream| {
            seen.fetch_add(1, Ordering::SeqCst);
            Handled::Respond(error(200, "answered"))
        };
        let mut out = Vec::new();
        std::thread::scope(|s| {
            s.spawn(|| connection(conn, &stop, 1 << 20, &handle));
            client.write_all(raw).unwrap();
            client.shutdown(std::net::Shutdown::Write).unwrap();
            client.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
            client.read_to_end(&mut out).unwrap();
        });
        (
            String::from_utf8_lossy(&out).into_owned(),
            seen.load(Ordering::SeqCst),
        )
    }

    #[test]
    fn conflicting_content_lengths_are_one_400_and_the_connection_closes() {
        let body = r#"{"from":"11,16","goal":"1,0"}"#;
        let raw = format!("POST /api/next HTTP/1.1\r\nContent-Length: 29\r\nContent-Length: 5\r\n\r\n{body}");
        let (out, seen) = exchange(raw.as_bytes());
        assert_eq!(seen, 0, "no request reached the handler: {out}");
        assert_eq!(out.matches("HTTP/1.1 ").count(), 1, "one answer: {out}");
        assert!(out.starts_with("HTTP/1.1 400 "), "{out}");
        assert!(
            out.contains("conflicting Content-Length headers: 29 and 5"),
            "{out}"
        );
        assert!(out.contains("Connection: close"), "{out}");
    }

    #[test]
    fn the_same_content_length_twice_is_taken() {
        let raw = "POST /api/next HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 2\r\nConnection: close\r\n\r\n{}";
        let (out, seen) = exchange(raw.as_bytes());
        assert_eq!(seen, 1, "{out}");
        assert!(out.starts_with("HTTP/1.1 200 "), "{out}");
    }

    #[test]
    fn any_transfer_encoding_is_refused_by_name() {
        for te in ["chunked", "gzip"] {
            let raw = format!("POST /api/next HTTP/1.1\r\nTransfer-Encoding: {te}\r\n\r\n");
            let (out, seen) = exchange(raw.as_bytes());
            assert_eq!(seen, 0, "{out}");
            assert!(out.starts_with("HTTP/1.1 411 "), "{out}");
            assert!(
                out.contains(&format!(
                    "request bodies with a Transfer-Encoding (here {te}) are not taken"
                )),
                "{out}"
            );
        }
    }
}
