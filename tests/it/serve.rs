//! `asad serve` over raw loopback HTTP: next actions that walk shortest
//! paths, a world learned in the background, and requests meant to break
//! it (path traversal, huge bodies, bad ids, bad methods), each a 4xx with
//! a JSON error while the server goes on answering.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{SocketAddr, TcpStream};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use asad::baseline::all_pairs_bfs;
use asad::world::{self, StateId};
use serde_json::{Value, json};

use crate::common::{asad_command, ok, s};

/// `asad serve ARGS --port 0`, and the address it printed.
struct Server {
    child: Child,
    addr: SocketAddr,
}

impl Server {
    fn start(args: &[&str]) -> Server {
        let mut child = asad_command()
            .arg("serve")
            .args(args)
            .args(["--port", "0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stderr.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let addr = line
            .split("http://")
            .nth(1)
            .and_then(|r| r.split('/').next())
            .unwrap_or_else(|| panic!("no address in {line:?}"))
            .parse()
            .unwrap();
        Server { child, addr }
    }

    /// Sends `raw` (a whole request) and returns the status and the body.
    fn raw(&self, raw: &[u8]) -> (u16, Vec<u8>) {
        let (status, _, body) = self.raw_with_head(raw);
        (status, body)
    }

    /// [`raw`](Self::raw), with the response's status line and headers.
    fn raw_with_head(&self, raw: &[u8]) -> (u16, String, Vec<u8>) {
        let mut c = TcpStream::connect(self.addr).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        // The server may answer (413) before reading a huge body; a
        // reset while writing is fine as long as the answer came.
        let _ = c.write_all(raw);
        let mut out = Vec::new();
        let _ = c.read_to_end(&mut out);
        let text = String::from_utf8_lossy(&out);
        let status = text
            .split(' ')
            .nth(1)
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no status in {text:?}"));
        let (head, body) = match out.windows(4).position(|w| w == b"\r\n\r\n") {
            Some(i) => (
                String::from_utf8_lossy(&out[..i]).into_owned(),
                out[i + 4..].to_vec(),
            ),
            None => (text.into_owned(), Vec::new()),
        };
        (status, head, body)
    }

    fn get(&self, path: &str) -> (u16, Value) {
        let (st, body) =
            self.raw(format!("GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").as_bytes());
        (st, serde_json::from_slice(&body).unwrap_or(Value::Null))
    }

    fn post(&self, path: &str, body: &[u8]) -> (u16, Value) {
        let mut req = format!(
            "POST {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
            body.len()
        )
        .into_bytes();
        req.extend_from_slice(body);
        let (st, body) = self.raw(&req);
        (st, serde_json::from_slice(&body).unwrap_or(Value::Null))
    }

    /// SIGTERM: the server stops cleanly, exit status 0.
    fn stop(mut self) {
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                assert!(st.success(), "{st:?}");
                return;
            }
            assert!(Instant::now() < deadline, "serve did not stop on SIGTERM");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// An error answer: a status in 400..500 and a JSON `error` message.
fn refused((status, v): (u16, Value), want: u16, says: &str) {
    assert_eq!(status, want, "{v}");
    let msg = v["error"]
        .as_str()
        .unwrap_or_else(|| panic!("no JSON error: {v}"));
    assert!(msg.contains(says), "{msg:?} should say {says:?}");
}

#[test]
fn next_actions_walk_shortest_paths_from_a_solved_table() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("g.tbl");
    let spec = "grid:10x10:0.2:7";
    ok(&["solve", spec, "-o", s(&table)]);
    let srv = Server::start(&[s(&table)]);
    let w = world::load(spec).unwrap().world;
    let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
    let (st, info) = srv.get("/api/world");
    assert_eq!(st, 200);
    assert_eq!(info["kind"], "grid");
    assert_eq!(info["mode"], "table");
    assert_eq!(info["states"], w.state_count());
    // From one corner to every state, by next actions alone: as many steps
    // as the exact distance, ending at the goal.
    let from = w.state_by_label("0,0").unwrap();
    for goal in (0..w.state_count() as StateId).filter(|&g| g != from) {
        let want = truth.distance(from, goal).unwrap();
        let (mut at, mut steps) = (from, 0u16);
        while at != goal {
            let (st, v) = srv.get(&format!(
                "/api/next?from={}&goal={}",
                w.state_label(at),
                w.state_label(goal)
            ));
            assert_eq!(st, 200, "{v}");
            at = v["to_id"].as_u64().unwrap() as StateId;
            steps += 1;
            assert!(steps <= want, "longer than the shortest path to {goal}");
        }
        assert_eq!(steps, want, "to {}", w.state_label(goal));
    }
    // The route endpoint: learned and true distance and the walk.
    let (_, r) = srv.get("/api/route?from=0,0&goal=9,9");
    assert_eq!(
        (r["learned_distance"].as_f64(), r["true_distance"].as_f64()),
        (Some(18.0), Some(18.0))
    );
    assert_eq!(r["path"].as_array().unwrap().len(), 19);
    // A batch, by labels and ids.
    let (st, v) = srv.post(
        "/api/next",
        json!({"queries": [{"from": "0,0", "goal": "9,9"}, {"from": 0, "goal": 0}]})
            .to_string()
            .as_bytes(),
    );
    assert_eq!(st, 200);
    assert_eq!(v["answers"][0]["learned_distance"], 18.0);
    assert_eq!(v["answers"][1]["at_goal"], true);
    // Heat map: distances from a state, in state-id order.
    let (_, d) = srv.get("/api/distances?from=0,0");
    let d = d["distances"].as_array().unwrap();
    assert_eq!(d.len(), w.state_count());
    for (g, x) in d.iter().enumerate() {
        assert_eq!(x.as_f64(), truth.distance(from, g as StateId).map(f64::from));
    }
    srv.stop();
}

#[test]
fn a_world_is_learned_in_the_background_until_exact() {
    // 320 free cells, 2 of them walled off from the walk's start: the
    // pairs to know are those of the other 318.
    let spec = "grid:20x20:0.2:3";
    let srv = Server::start(&[spec, "--steps-per-second", "0"]);
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        let (st, v) = srv.get("/api/status");
        assert_eq!(st, 200);
        if v["done"] == true {
            break v;
        }
        assert!(Instant::now() < deadline, "not exact in 60 s: {v}");
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(status["mode"], "learning");
    assert_eq!(status["fraction_known"], 1.0);
    assert_eq!(status["fraction_exact"], 1.0);
    assert_eq!(status["pairs_exact"], status["pairs_reachable"]);
    let w = world::load(spec).unwrap().world;
    let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
    let all: u64 = (0..w.state_count() as StateId)
        .flat_map(|a| (0..w.state_count() as StateId).map(move |b| (a, b)))
        .filter(|&(a, b)| truth.distance(a, b).is_some_and(|d| d != u16::MAX))
        .count() as u64;
    let r = status["pairs_reachable"].as_u64().unwrap();
    assert!(r < all && status["states_known"] == 318, "{status}");
    // The event stream sends the same status.
    let mut c = TcpStream::connect(srv.addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    c.write_all(b"GET /api/events HTTP/1.1\r\nHost: x\r\n\r\n")
        .unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    while !String::from_utf8_lossy(&got).contains("\n\n{") && !String::from_utf8_lossy(&got).contains("}\n\n")
    {
        let n = c.read(&mut buf).unwrap();
        assert!(n > 0, "the stream closed: {}", String::from_utf8_lossy(&got));
        got.extend_from_slice(&buf[..n]);
    }
    let text = String::from_utf8_lossy(&got);
    assert!(text.contains("text/event-stream"), "{text}");
    let data = text.split("data: ").nth(1).unwrap().split("\n\n").next().unwrap();
    let v: Value = serde_json::from_str(data).unwrap();
    assert_eq!(v["fraction_exact"], 1.0);
    drop(c);
    srv.stop();
}

#[test]
fn bad_requests_get_4xx_json_errors_and_the_server_goes_on() {
    let srv = Server::start(&["paper-arm:20", "--steps-per-second", "0"]);
    // Nothing outside the three embedded files is served: no path reads a file.
    for p in [
        "/../../../../etc/passwd",
        "/..%2f..%2fetc%2fpasswd",
        "/%2e%2e/Cargo.toml",
        "/src/main.rs",
        "/app.js/../../Cargo.toml",
        "//etc/passwd",
        "/api/../Cargo.toml",
    ] {
        let (st, body) =
            srv.raw(format!("GET {p} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").as_bytes());
        assert_eq!(st, 404, "{p}");
        let text = String::from_utf8_lossy(&body);
        assert!(
            !text.contains("root:") && !text.contains("[package]"),
            "{p}: {text}"
        );
        assert!(serde_json::from_slice::<Value>(&body).unwrap()["error"].is_string());
    }
    refused(
        srv.get("/api/next?from=0,5&goal=nowhere"),
        400,
        "unknown state 'nowhere'",
    );
    refused(srv.get("/api/next?goal=0,5"), 400, "missing 'from'");
    refused(srv.get("/api/next?from=%ZZ&goal=0,5"), 400, "percent-encoding");
    refused(srv.get("/api/next?from=%FF&goal=0,5"), 400, "UTF-8");
    refused(srv.get("/api/pick?x=NaN&y=1&from=0,5"), 400, "finite");
    refused(srv.get("/api/pick?x=abc&y=1&from=0,5"), 400, "number");
    refused(srv.get("/api/nothing"), 404, "no such endpoint");
    let long = "x".repeat(100_000);
    refused(
        srv.get(&format!("/api/next?from={long}&goal=0,5")),
        400,
        "unknown state",
    );
    for (body, says) in [
        (&b"not json"[..], "not JSON"),
        (br#"{"from": 99999, "goal": 0}"#, "state id 99999"),
        (br#"{"from": -1, "goal": 0}"#, "state id -1"),
        (br#"{"from": 1.5, "goal": 0}"#, "state id 1.5"),
        (br#"{"from": [1], "goal": 0}"#, "label (string) or id"),
        (br#"[1, 2]"#, "a query is an object"),
        (br#"{"queries": 3}"#, "must be an array"),
        (
            br#"{"queries": [{"from": 0, "goal": 0}, {"from": 0}]}"#,
            "query 1: missing 'goal'",
        ),
    ] {
        refused(srv.post("/api/next", body), 400, says);
    }
    // Too big: the body, and the batch.
    refused(
        srv.post("/api/next", &vec![b' '; 2 << 20]),
        413,
        "over 1048576 bytes",
    );
    let many: Vec<Value> = (0..10_001).map(|_| json!({"from": 0, "goal": 1})).collect();
    refused(
        srv.post("/api/next", json!({"queries": many}).to_string().as_bytes()),
        413,
        "10001 queries",
    );
    // A wrong method on any page or endpoint that exists is a 405 saying
    // what it takes, never a 404 that says it does not exist.
    for (path, takes) in [
        ("/", "GET"),
        ("/app.js", "GET"),
        ("/style.css", "GET"),
        ("/api/world", "GET"),
        ("/api/status", "GET"),
        ("/api/route", "GET"),
        ("/api/distances", "GET"),
        ("/api/pick", "GET"),
        ("/api/events", "GET"),
        ("/api/next", "GET, POST"),
        ("/api/change", "POST"),
    ] {
        for method in ["DELETE", "POST", "PUT", "HEAD", "PATCH"] {
            if takes.contains(method) {
                continue;
            }
            let (st, head, body) = srv.raw_with_head(
                format!(
                    "{method} {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 0\r\n\r\n"
                )
                .as_bytes(),
            );
            assert!(
                head.contains(&format!("\r\nAllow: {takes}\r\n")),
                "{method} {path}: {head}"
            );
            if method == "HEAD" {
                // Its status and headers only: a body would be read as the
                // next response.
                assert!(
                    head.starts_with("HTTP/1.1 405 ") && body.is_empty(),
                    "{path}: {head} {body:?}"
                );
                continue;
            }
            refused(
                (st, serde_json::from_slice(&body).unwrap_or(Value::Null)),
                405,
                &format!("{method} is not allowed on {path}: it takes {takes}"),
            );
        }
    }
    refused(srv.post("/api/nothing", b"{}"), 404, "no such page or endpoint");
    // Garbage that is not HTTP: the connection is dropped or refused, the
    // server lives on.
    let mut c = TcpStream::connect(srv.addr).unwrap();
    let _ = c.write_all(b"\x00\x01\x02 garbage\r\n\r\n");
    drop(c);
    let (st, body) = srv.raw(b"\x00\x01\x02 garbage\r\n\r\n");
    assert_eq!(st, 400);
    assert!(serde_json::from_slice::<Value>(&body).unwrap()["error"].is_string());
    let (st, body) = srv.raw(b"GET /api/status HTTP/1.1\r\nContent-Length: ten\r\n\r\n");
    assert_eq!(st, 400);
    assert!(String::from_utf8_lossy(&body).contains("Content-Length"));
    let headers: String = (0..100).map(|i| format!("X-H{i}: {i}\r\n")).collect();
    let (st, _) = srv.raw(format!("GET /api/status HTTP/1.1\r\n{headers}\r\n").as_bytes());
    assert_eq!(st, 431);
    // Still answering, the page too.
    let (st, body) = srv.raw(b"GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    assert_eq!(st, 200);
    assert!(String::from_utf8_lossy(&body).contains("<canvas id=\"cells\""));
    let (st, v) = srv.get("/api/pick?x=3&y=14&from=0,5");
    assert_eq!(st, 200, "{v}");
    assert!(v["distance_to_point"].as_f64().unwrap() < 3.0, "{v}");
    // A grid has no workspace to pick in.
    srv.stop();
    let g = Server::start(&["grid:6x6:0:1"]);
    refused(g.get("/api/pick?x=1&y=1&from=0,0"), 400, "not an arm");
    g.stop();
}

#[test]
fn serve_refuses_what_it_cannot_serve() {
    let o = crate::common::asad(&["serve", "no-such-world", "--port", "0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown world"));
    let o = crate::common::asad(&["serve", "grid:2048x1024:0:1", "--port", "0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("more than the 1048576"),
        "{o:?}"
    );
    // A port that is taken.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let o = crate::common::asad(&["serve", "grid:4x4:0:1", "--port", &port]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("cannot listen on 127.0.0.1"),
        "{o:?}"
    );
}

/// A table file is loaded under `--memory-limit`, as `eval` loads it (it
/// was loaded under a fixed 8 GiB, whatever the limit said).
#[test]
fn a_table_over_the_memory_limit_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("t.tbl");
    // 1024 states: 3 MiB of u16 table, over a limit of 1 MiB.
    ok(&["solve", "grid:32x32:0:1", "-o", s(&table)]);
    let mut child = asad_command()
        .args(["--memory-limit", "1", "serve", s(&table), "--port", "0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`asad --memory-limit 1 serve` served a 3 MiB table");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("more than the limit of 1048576 bytes") && err.contains("--memory-limit"),
        "{err}"
    );
    // The same table under the default limit is served.
    Server::start(&[s(&table)]).stop();
}

/// Polls `/api/status` until `until` holds (60 s at most).
fn wait_status(srv: &Server, what: &str, until: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let (st, v) = srv.get("/api/status");
        assert_eq!(st, 200);
        if until(&v) {
            return v;
        }
        assert!(Instant::now() < deadline, "{what}: not in 60 s: {v}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_cell_toggled_while_learning_is_noticed_and_the_table_recovers() {
    use asad::World as _;
    use asad::world::changing::{ChangingWorld, Schedule, ScheduleSpec};
    let spec = "grid:6x6:0";
    let srv = Server::start(&[spec, "--steps-per-second", "0"]);
    let (_, info) = srv.get("/api/world");
    assert_eq!(info["changeable"], true);
    let before = wait_status(&srv, "exact before the change", |v| v["done"] == true);
    assert_eq!(before["live"]["changes"], 0);
    assert_eq!(before["live"]["detections_total"], 0);
    // A wall across the middle: x = 2, y = 1..3.
    let (st, v) = srv.post("/api/change", br#"{"block": ["2,1", "2,2", "2,3"]}"#);
    assert_eq!(st, 200, "{v}");
    assert_eq!(
        (v["change"].as_u64(), v["what"].as_str()),
        (Some(1), Some("block 2,1 2,2 2,3"))
    );
    assert!(v["transitions"].as_u64().unwrap() > 0, "{v}");
    let (_, info) = srv.get("/api/world");
    let free = info["cells"]["free"].as_str().unwrap().as_bytes();
    for y in 1..=3 {
        assert_eq!(free[y * 6 + 2], b'0', "cell 2,{y} is drawn blocked");
    }
    assert_eq!(free[2], b'1');
    // Noticed model-free (outcomes differ from the last time), repaired,
    // and exact again for the world as it is now: 33 cells, every pair.
    let after = wait_status(&srv, "exact after the change", |v| {
        v["done"] == true && v["live"]["changes"] == 1
    });
    assert!(
        after["live"]["detections"]["outcome"].as_u64().unwrap() > 0,
        "{after}"
    );
    assert!(
        after["live"]["detections"]["raised"].as_u64().unwrap() > 0,
        "{after}"
    );
    assert_eq!(after["pairs_reachable"], 33 * 33);
    assert_eq!(
        (after["fraction_known"].as_f64(), after["fraction_exact"].as_f64()),
        (Some(1.0), Some(1.0))
    );
    assert!(
        after["steps"].as_u64() > before["steps"].as_u64(),
        "it explored again"
    );
    // Next actions drive around the wall, as many steps as the truth of
    // the changed world.
    let w = world::load(spec).unwrap().world;
    let schedule = Schedule::parse("[[change]]\nat = 0\nblock = [\"2,1\", \"2,2\", \"2,3\"]\n", "c").unwrap();
    let mut cw = ChangingWorld::new(&*w, spec, &ScheduleSpec::Given(schedule), 0, "c").unwrap();
    cw.apply_due(0);
    let truth = all_pairs_bfs::<u16, _>(&cw, u128::MAX).unwrap();
    for (from, goal) in [("0,2", "4,2"), ("1,1", "3,3"), ("5,5", "0,0")] {
        let (f, g) = (cw.state_by_label(from).unwrap(), cw.state_by_label(goal).unwrap());
        let (mut at, mut steps) = (from.to_string(), 0u16);
        while at != goal {
            let (st, v) = srv.get(&format!("/api/next?from={at}&goal={goal}"));
            assert_eq!(st, 200, "{v}");
            at = v["to"].as_str().unwrap().to_string();
            assert!(
                !["2,1", "2,2", "2,3"].contains(&at.as_str()),
                "walked into the wall: {v}"
            );
            steps += 1;
            assert!(steps < 100, "no end from {from} to {goal}");
        }
        assert_eq!(Some(steps), truth.distance(f, g), "{from} -> {goal}");
    }
    // Freeing a cell again opens the wall; noticed too.
    let (st, _) = srv.post("/api/change", br#"{"free": ["2,2"]}"#);
    assert_eq!(st, 200);
    let again = wait_status(&srv, "exact after the second change", |v| {
        v["done"] == true && v["live"]["changes"] == 2
    });
    assert_eq!(again["pairs_reachable"], 34 * 34);
    assert!(
        again["live"]["detections_total"].as_u64() > after["live"]["detections_total"].as_u64(),
        "{again}"
    );
    // Bad changes: 4xx with a JSON error, and the world is unchanged.
    refused(
        srv.post("/api/change", br#"{"blok": ["1,1"]}"#),
        400,
        "unknown field `blok`",
    );
    refused(
        srv.post("/api/change", br#"{"block": ["9,9"]}"#),
        400,
        "cell 9,9 is off the 6x6 grid",
    );
    refused(
        srv.post("/api/change", br#"{"block": ["x"]}"#),
        400,
        "expected \"x,y\"",
    );
    refused(
        srv.post("/api/change", br#"{"move_obstacle": 1, "by": [1, 0]}"#),
        400,
        "does not apply to grid:6x6:0",
    );
    refused(srv.post("/api/change", br#"{}"#), 400, "exactly one of");
    for body in [
        &br#"{"block": []}"#[..],
        br#"{"free": []}"#,
        br#"{"block": [], "free": []}"#,
    ] {
        refused(
            srv.post("/api/change", body),
            400,
            "the change blocks and frees no cell: there is nothing to change",
        );
    }
    for (body, given) in [(&b"[]"[..], "an array"), (b"null", "null"), (b"3", "a number")] {
        refused(
            srv.post("/api/change", body),
            400,
            &format!(
                r#"the body must be a JSON object with "block" and/or "free" lists of cells: {{"block": ["x,y", …], "free": ["x,y", …]}}, not {given}"#
            ),
        );
    }
    refused(srv.post("/api/change", b"[1, 2"), 400, "not JSON");
    refused(srv.get("/api/change"), 405, "POST a change");
    let (_, v) = srv.get("/api/status");
    assert_eq!(v["live"]["changes"], 2);
    srv.stop();
}

#[test]
fn a_blocked_cell_answers_no_more() {
    let srv = Server::start(&["grid:8x8:0", "--steps-per-second", "0"]);
    let (st, v) = srv.post("/api/change", br#"{"block": ["2,0", "3,0"]}"#);
    assert_eq!(st, 200, "{v}");
    let (_, info) = srv.get("/api/world");
    let labels = info["labels"].as_array().unwrap();
    let id = |l: &str| labels.iter().position(|x| x == l).unwrap();
    // Named as the start or the goal, by label or by id, in every endpoint
    // that takes a state: a 409 naming it, never a move onto itself.
    let gone = "is not present in world 'grid:8x8:0' now";
    for path in [
        "/api/next?from=2,0&goal=5,5",
        "/api/next?from=5,5&goal=3,0",
        "/api/route?from=2,0&goal=5,5",
        "/api/route?from=5,5&goal=3,0",
        "/api/distances?from=2,0",
    ] {
        let (st, v) = srv.get(path);
        assert_eq!(st, 409, "{path}: {v}");
        let msg = v["error"].as_str().unwrap();
        assert!(msg.contains(gone) && msg.contains(",0' for '"), "{path}: {msg}");
    }
    refused(
        srv.post("/api/next", br#"{"from": "2,0", "goal": "5,5"}"#),
        409,
        "state '2,0' for 'from' is not present",
    );
    refused(
        srv.post(
            "/api/next",
            json!({"queries": [{"from": "0,0", "goal": "5,5"}, {"from": "5,5", "goal": id("3,0")}]})
                .to_string()
                .as_bytes(),
        ),
        409,
        "query 1: state '3,0' for 'goal' is not present",
    );
    // Present states still answer, and see no distance to the blocked ones.
    let (st, v) = srv.get("/api/distances?from=0,0");
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["distances"][id("2,0")], Value::Null, "{v}");
    assert_eq!(v["distances"][id("3,0")], Value::Null, "{v}");
    let (st, v) = srv.get("/api/next?from=0,0&goal=5,5");
    assert_eq!(st, 200, "{v}");
    // Freed again, the same cell answers again.
    let (st, v) = srv.post("/api/change", br#"{"free": ["2,0"]}"#);
    assert_eq!(st, 200, "{v}");
    let (st, v) = srv.get("/api/next?from=2,0&goal=5,5");
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["from"], "2,0");
    refused(
        srv.get("/api/next?from=2,0&goal=3,0"),
        409,
        "state '3,0' for 'goal'",
    );
    srv.stop();
}

#[test]
fn a_table_file_cannot_change() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("g.tbl");
    ok(&["solve", "grid:4x4:0", "-o", s(&table)]);
    let srv = Server::start(&[s(&table)]);
    let (_, info) = srv.get("/api/world");
    assert_eq!(info["changeable"], Value::Null);
    let (_, st) = srv.get("/api/status");
    assert_eq!(st["live"], Value::Null, "no change fields for a fixed table");
    refused(
        srv.post("/api/change", br#"{"block": ["1,1"]}"#),
        409,
        "serve a world to change it",
    );
    srv.stop();
}

#[test]
fn many_connections_opened_at_once_are_all_answered_at_once() {
    // tiny_http's pool could leave a connection accepted in a burst queued
    // until another closed (seconds); a thread per connection has no queue.
    let srv = Server::start(&["grid:6x6:0:1", "--steps-per-second", "0"]);
    let mut conns: Vec<TcpStream> = (0..48).map(|_| TcpStream::connect(srv.addr).unwrap()).collect();
    let t = Instant::now();
    for c in &mut conns {
        c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        c.write_all(b"GET /api/next?from=0,0&goal=5,5 HTTP/1.1\r\nHost: x\r\n\r\n")
            .unwrap();
    }
    for c in &mut conns {
        let mut got = Vec::new();
        let mut buf = [0u8; 4096];
        while !got.ends_with(b"}") {
            let n = c.read(&mut buf).unwrap();
            assert!(n > 0, "closed: {}", String::from_utf8_lossy(&got));
            got.extend_from_slice(&buf[..n]);
        }
        assert!(
            got.starts_with(b"HTTP/1.1 200 OK\r\n"),
            "{}",
            String::from_utf8_lossy(&got)
        );
    }
    assert!(
        t.elapsed() < Duration::from_secs(3),
        "{:?} for 48 answers",
        t.elapsed()
    );
    // Keep-alive: a second request on each connection is answered too.
    for c in &mut conns {
        c.write_all(b"GET /api/status HTTP/1.1\r\nHost: x\r\n\r\n")
            .unwrap();
        let mut buf = [0u8; 64];
        let n = c.read(&mut buf).unwrap();
        assert!(
            buf[..n].starts_with(b"HTTP/1.1 200"),
            "{}",
            String::from_utf8_lossy(&buf[..n])
        );
    }
    // What it does not take: chunked bodies (411), and a body announced
    // with Expect: 100-continue is asked for.
    let (st, _) = srv.raw(
        b"POST /api/next HTTP/1.1\r\nHost: x\r\nConnection: close\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n",
    );
    assert_eq!(st, 411);
    let mut c = TcpStream::connect(srv.addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let body = br#"{"from": "0,0", "goal": "1,0"}"#;
    write!(
        c,
        "POST /api/next HTTP/1.1\r\nHost: x\r\nConnection: close\r\nExpect: 100-continue\r\nContent-Length: {}\r\n\r\n",
        body.len()
    )
    .unwrap();
    let mut buf = [0u8; 64];
    let n = c.read(&mut buf).unwrap();
    assert!(
        buf[..n].starts_with(b"HTTP/1.1 100 Continue\r\n\r\n"),
        "{:?}",
        String::from_utf8_lossy(&buf[..n])
    );
    c.write_all(body).unwrap();
    let mut rest = Vec::new();
    let _ = c.read_to_end(&mut rest);
    let text = String::from_utf8_lossy(&buf[..n]).to_string() + &String::from_utf8_lossy(&rest);
    assert!(
        text.contains("200 OK") && text.contains("\"to\":\"1,0\""),
        "{text}"
    );
    srv.stop();
}

/// Opens `/api/events` and returns the connection and the status line.
fn open_stream(srv: &Server) -> (TcpStream, String) {
    let mut c = TcpStream::connect(srv.addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    c.write_all(b"GET /api/events HTTP/1.1\r\nHost: x\r\n\r\n")
        .unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 1024];
    while !got.windows(4).any(|w| w == b"\r\n\r\n") {
        let n = c.read(&mut buf).unwrap();
        assert!(n > 0, "closed: {}", String::from_utf8_lossy(&got));
        got.extend_from_slice(&buf[..n]);
    }
    let text = String::from_utf8_lossy(&got);
    (c, text.lines().next().unwrap_or_default().to_string())
}

#[test]
fn a_closed_event_stream_frees_its_slot_at_once() {
    // A table: its status never changes, so a stream only gets a comment
    // every 5 s. A closed stream used to keep its slot until a write to it
    // failed, seconds later; 16 closed ones refused every new one as long.
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("g.tbl");
    ok(&["solve", "grid:4x4:0", "-o", s(&table)]);
    let srv = Server::start(&[s(&table)]);
    let streams: Vec<TcpStream> = (0..16)
        .map(|i| {
            let (c, status) = open_stream(&srv);
            assert_eq!(status, "HTTP/1.1 200 OK", "stream {i}");
            c
        })
        .collect();
    let (_, status) = open_stream(&srv);
    assert!(status.starts_with("HTTP/1.1 503 "), "a 17th stream: {status}");
    drop(streams);
    let closed = Instant::now();
    loop {
        let (c, status) = open_stream(&srv);
        if status == "HTTP/1.1 200 OK" {
            drop(c);
            break;
        }
        assert!(
            closed.elapsed() < Duration::from_secs(2),
            "{status} {:?} after closing 16 streams",
            closed.elapsed()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // All 16 slots are free, not just one.
    std::thread::sleep(Duration::from_millis(300));
    let again: Vec<(TcpStream, String)> = (0..16).map(|_| open_stream(&srv)).collect();
    for (i, (_, status)) in again.iter().enumerate() {
        assert_eq!(status, "HTTP/1.1 200 OK", "stream {i} opened again");
    }
    drop(again);
    srv.stop();
}

#[test]
fn a_state_blocked_while_it_is_asked_for_never_gets_a_stale_answer() {
    // The presence check and the look-up read the world once: a change
    // between them used to answer for a blocked state as if it were
    // present, with a move onto itself (every action there stays put).
    let srv = Server::start(&["grid:8x8:0", "--steps-per-second", "0"]);
    wait_status(&srv, "exact", |v| v["done"] == true);
    let done = std::sync::atomic::AtomicBool::new(false);
    let (mut answered, mut refused) = (0u32, 0u32);
    std::thread::scope(|scope| {
        scope.spawn(|| {
            // Cell 3,3 blocked and freed in turn (well below the 10,000
            // changes a server makes).
            for i in 0..3000 {
                let body = if i % 2 == 0 {
                    r#"{"block": ["3,3"]}"#
                } else {
                    r#"{"free": ["3,3"]}"#
                };
                let (st, v) = srv.post("/api/change", body.as_bytes());
                assert_eq!(st, 200, "{v}");
            }
            done.store(true, std::sync::atomic::Ordering::SeqCst);
        });
        let c = TcpStream::connect(srv.addr).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let mut reader = BufReader::new(c.try_clone().unwrap());
        let mut c = c;
        while !done.load(std::sync::atomic::Ordering::SeqCst) {
            c.write_all(b"GET /api/next?from=3,3&goal=7,7 HTTP/1.1\r\nHost: x\r\n\r\n")
                .unwrap();
            let (status, body) = read_response(&mut reader);
            let v: Value = serde_json::from_slice(&body).unwrap();
            match status {
                200 => {
                    answered += 1;
                    assert_ne!(
                        v["to_id"], v["from_id"],
                        "a stale answer for a blocked state: {v}"
                    );
                }
                409 => refused += 1,
                _ => panic!("{status}: {v}"),
            }
        }
    });
    assert!(
        answered > 0 && refused > 0,
        "{answered} answered, {refused} refused"
    );
    srv.stop();
}

/// One response from a keep-alive connection: the status and the body
/// (by its Content-Length).
fn read_response(r: &mut BufReader<TcpStream>) -> (u16, Vec<u8>) {
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    let status = line
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{line:?}"));
    let mut length = 0;
    loop {
        let mut h = String::new();
        r.read_line(&mut h).unwrap();
        if h == "\r\n" {
            break;
        }
        if let Some(v) = h.to_ascii_lowercase().strip_prefix("content-length:") {
            length = v.trim().parse().unwrap();
        }
    }
    let mut body = vec![0; length];
    r.read_exact(&mut body).unwrap();
    (status, body)
}
