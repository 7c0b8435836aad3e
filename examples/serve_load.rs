//! A bounded load test of `asad serve`'s next-action API, on loopback only:
//! CONNS keep-alive connections, each sending requests one after another
//! for at most SECONDS or REQUESTS in all, whichever comes first; then
//! throughput (requests and look-ups per second) and latency percentiles.
//!
//! ```text
//! asad serve paper-arm.tbl --port 8017 &
//! cargo run --release --example serve_load -- [ADDR] [CONNS] [SECONDS] [REQUESTS] [BATCH]
//! ```
//!
//! BATCH 1 (the default) sends `GET /api/next?from=…&goal=…`, one look-up a
//! request; BATCH > 1 sends `POST /api/next` with that many queries. The
//! queries are random (from, goal) state ids of the world, from a fixed
//! seed. Only 127.0.0.0/8 and ::1 addresses are accepted.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, d: &str| args.get(i).cloned().unwrap_or_else(|| d.to_string());
    let addr: SocketAddr = arg(0, "127.0.0.1:8017").parse().expect("ADDR is ip:port");
    assert!(
        addr.ip().is_loopback(),
        "the load test sends to loopback addresses only"
    );
    let conns: usize = arg(1, "8").parse().expect("CONNS");
    let seconds: f64 = arg(2, "5").parse().expect("SECONDS");
    let max_requests: u64 = arg(3, "2000000").parse().expect("REQUESTS");
    let batch: usize = arg(4, "1").parse().expect("BATCH");
    assert!((1..=256).contains(&conns) && seconds <= 120.0 && (1..=10_000).contains(&batch));

    let states = world_states(addr);
    let sent = AtomicU64::new(0);
    let deadline = Instant::now() + Duration::from_secs_f64(seconds);
    let started = Instant::now();
    let latencies: Vec<Vec<f64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..conns)
            .map(|c| {
                let sent = &sent;
                s.spawn(move || {
                    let mut rng = 0x9E37_79B9_7F4A_7C15u64 ^ (c as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
                    let mut next = || {
                        // xorshift64*: deterministic queries, no dependency.
                        rng ^= rng >> 12;
                        rng ^= rng << 25;
                        rng ^= rng >> 27;
                        (rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) % states
                    };
                    let mut conn = Conn::open(addr);
                    let mut lat = Vec::new();
                    while Instant::now() < deadline && sent.fetch_add(1, Ordering::Relaxed) < max_requests {
                        let req = if batch == 1 {
                            format!("GET /api/next?from={}&goal={} HTTP/1.1\r\nHost: l\r\n\r\n", id_label(next()), id_label(next()))
                        } else {
                            let qs: Vec<String> = (0..batch)
                                .map(|_| format!("{{\"from\":{},\"goal\":{}}}", next(), next()))
                                .collect();
                            let body = format!("{{\"queries\":[{}]}}", qs.join(","));
                            format!(
                                "POST /api/next HTTP/1.1\r\nHost: l\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
                                body.len()
                            )
                        };
                        let t = Instant::now();
                        let status = conn.request(req.as_bytes());
                        lat.push(t.elapsed().as_secs_f64());
                        assert_eq!(status, 200, "a next-action request failed");
                    }
                    lat
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a client thread"))
            .collect()
    });
    let wall = started.elapsed().as_secs_f64();
    let mut all: Vec<f64> = latencies.into_iter().flatten().collect();
    all.sort_by(f64::total_cmp);
    let n = all.len();
    let pct = |p: f64| all[((n as f64 * p) as usize).min(n - 1)] * 1e3;
    println!(
        "{n} requests of {batch} look-up{} over {conns} connections in {wall:.2} s: {:.0} requests/s, {:.0} look-ups/s; latency p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        if batch == 1 { "" } else { "s" },
        n as f64 / wall,
        (n * batch) as f64 / wall,
        pct(0.5),
        pct(0.99),
        all[n - 1] * 1e3
    );
}

/// A GET query names a state by label; this test uses ids, which the
/// labels endpoint maps. `#` ids are not labels, so GET requests use the
/// world's own labels, fetched once.
fn id_label(id: u64) -> String {
    LABELS.with(|l| l.borrow()[id as usize].clone())
}

thread_local! {
    static LABELS: std::cell::RefCell<Vec<String>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The world's state count, and its labels (percent-encoded) for this
/// thread and every client thread's first use.
fn world_states(addr: SocketAddr) -> u64 {
    let mut c = Conn::open(addr);
    let (status, body) = c.request_body(b"GET /api/world HTTP/1.1\r\nHost: l\r\n\r\n");
    assert_eq!(status, 200, "GET /api/world");
    let v: serde_json::Value = serde_json::from_slice(&body).expect("world JSON");
    let labels: Vec<String> = v["labels"]
        .as_array()
        .expect("labels")
        .iter()
        .map(|l| {
            l.as_str()
                .expect("a label")
                .replace('%', "%25")
                .replace(',', "%2C")
                .replace(' ', "%20")
        })
        .collect();
    let n = labels.len() as u64;
    GLOBAL_LABELS.set(labels).expect("set once");
    n
}

static GLOBAL_LABELS: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();

/// One keep-alive connection.
struct Conn {
    r: BufReader<TcpStream>,
    w: TcpStream,
}

impl Conn {
    fn open(addr: SocketAddr) -> Conn {
        let s = TcpStream::connect(addr).expect("connect to the server");
        s.set_nodelay(true).expect("nodelay");
        s.set_read_timeout(Some(Duration::from_secs(30)))
            .expect("timeout");
        if let Some(l) = GLOBAL_LABELS.get() {
            LABELS.with(|t| *t.borrow_mut() = l.clone());
        }
        Conn {
            r: BufReader::new(s.try_clone().expect("clone")),
            w: s,
        }
    }

    fn request(&mut self, req: &[u8]) -> u16 {
        self.request_body(req).0
    }

    /// Sends a request and reads the response (Content-Length bodies).
    fn request_body(&mut self, req: &[u8]) -> (u16, Vec<u8>) {
        self.w.write_all(req).expect("send");
        let mut line = String::new();
        self.r.read_line(&mut line).expect("status line");
        let status = line
            .split(' ')
            .nth(1)
            .and_then(|s| s.parse().ok())
            .expect("a status");
        let mut len = 0usize;
        loop {
            line.clear();
            self.r.read_line(&mut line).expect("a header");
            let h = line.trim_end();
            if h.is_empty() {
                break;
            }
            if let Some((k, v)) = h.split_once(':')
                && k.eq_ignore_ascii_case("content-length")
            {
                len = v.trim().parse().expect("a length");
            }
        }
        let mut body = vec![0; len];
        self.r.read_exact(&mut body).expect("the body");
        (status, body)
    }
}
