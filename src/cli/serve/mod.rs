//! `asad serve`: a local web page to watch the agent, and an HTTP API for
//! next actions (docs/serve.md). The page is three files compiled into the
//! binary; nothing is read from disk after start-up.

mod app;
mod http;
mod live;
mod world_json;

use std::io::{Read as _, Write as _};
use std::net::SocketAddr;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use asad::table::Table;
use asad::train::Config;
use asad::world::analysis::distance_kind_for;
use asad::world::changing::{ChangingWorld, Schedule, ScheduleSpec};
use asad::world::{self as lib_world};
use asad::{Distance, Model, persist, with_table};
use serde_json::{Value, json};

use app::{Answer, App, Refusal, Source, Worlds, bad};
use http::{Handled, Request, Response};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(
        help = concat!(
            "A table file (from `learn -o` or `solve -o`), or a world to learn in the background (",
            super::world_forms_brief!(),
            ")"
        ),
        long_help = concat!(
            "A table file (from `learn -o` or `solve -o`): the agent follows it. ",
            "Or a world: it is learned in the background, and the page shows the table filling in. One of:\n",
            super::world_forms!()
        )
    )]
    input: String,
    /// The port to listen on (0: any free port; the address is printed).
    #[arg(long, short, default_value_t = 8017)]
    port: u16,
    /// The address to listen on. The default takes connections from this
    /// machine only; anything else lets the network ask.
    #[arg(long, default_value = "127.0.0.1")]
    bind: std::net::IpAddr,
    /// Accepted so that scripts that pass it still run, and otherwise
    /// ignored: every connection has a thread of its own (at most 256
    /// connections at once).
    #[arg(long, default_value_t = 4, hide = true, value_parser = clap::value_parser!(u16).range(1..=64))]
    threads: u16,
    /// Learning a world: the most steps per second, so that the table
    /// fills in slowly enough to watch (0: as fast as it goes).
    #[arg(long, value_name = "N", default_value_t = 20_000)]
    steps_per_second: u64,
    /// Learning a world: the seed of the start state and the explorer, as
    /// in `asad learn`.
    #[arg(long, default_value_t = asad::train::DEFAULT_SEED)]
    seed: u64,
}

/// Request bodies larger than this are refused (413).
const MAX_BODY: usize = 1 << 20;
/// Event streams open at once; more are refused (503) so that they cannot
/// take every thread.
const MAX_STREAMS: usize = 16;
/// Worlds with more states than this are refused: the page draws every
/// state and `/api/world` lists them.
const MAX_STATES: usize = 1 << 20;
/// The most memory the exact solution (for the fraction of pairs known and
/// exact) may take; beyond it those fractions are not shown.
const TRUTH_LIMIT: u128 = 1 << 30;

const INDEX_HTML: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const STYLE_CSS: &str = include_str!("page/style.css");

pub fn run(args: Args, limit: u128) -> Result<String> {
    let _ignored = args.threads;
    let mut magic = [0u8; 8];
    // A compressed table too: loading it as a table says what it is, where
    // reading it as a world file would report its bytes as not UTF-8.
    let is_table = std::fs::File::open(&args.input)
        .and_then(|mut f| f.read_exact(&mut magic))
        .is_ok_and(|()| &magic == persist::MAGIC || &magic == asad::compress::CPD_MAGIC);
    if is_table {
        // The table must fit in --memory-limit, as for `eval` and `export`.
        let (file, _, world) =
            persist::load_all(Path::new(&args.input), limit).map_err(super::memory_hint)?;
        check_size(&*world, &args.input)?;
        let name = file.meta.world.spec.clone();
        with_table!(file.table, t => serve(&args, limit, Worlds::Fixed(world), name, Source::Fixed(t), None))
    } else {
        let loaded = lib_world::load(&args.input)?;
        check_size(&*loaded.world, &args.input)?;
        let kind = distance_kind_for(&*loaded.world);
        let name = loaded.source.spec.clone();
        let config = Config::new(None, limit);
        asad::with_distance!(kind, D => {
            let n = loaded.world.state_count();
            asad::table::check_size::<D>(n, limit)
                .map_err(super::memory_hint)
                .with_context(|| format!("learning '{}' to serve it", args.input))?;
            let mut learner = asad::learn::Learner::<D>::new(config.rule, loaded.world.action_count())
                .with_consolidation(config.consolidate);
            learner.reserve(n);
            let (world, live) = changeable(loaded.world, &name)?;
            serve(&args, limit, world, name, Source::Learning(Box::new(std::sync::Mutex::new(learner))), live)
        })
    }
}

/// A world learned in the background that the user may change (a grid,
/// map, arm scene or graph file) becomes a [`ChangingWorld`] with no
/// scheduled change: the same states, ids and transitions until a request
/// changes it. Other worlds stay fixed.
fn changeable(world: Box<dyn Model + Send + Sync>, name: &str) -> Result<(Worlds, Option<live::Live>)> {
    let Some(geometry) = world_json::Geometry::of(&*world) else {
        return Ok((Worlds::Fixed(world), None));
    };
    let none = ScheduleSpec::Given(Schedule { changes: Vec::new() });
    let cw = ChangingWorld::new(&*world, name, &none, 0, "no schedule")?;
    Ok((
        Worlds::Changing(Box::new(std::sync::RwLock::new(cw))),
        Some(live::Live::new(geometry)),
    ))
}

fn check_size(w: &dyn Model, input: &str) -> Result<()> {
    let n = w.state_count();
    if n > MAX_STATES {
        bail!(
            "'{input}' has {n} states, more than the {MAX_STATES} the page can show; serve a smaller world"
        );
    }
    Ok(())
}

fn serve<D: Distance>(
    args: &Args,
    limit: u128,
    world: Worlds,
    name: String,
    source: Source<D>,
    live: Option<live::Live>,
) -> Result<String>
where
    Table<D>: Sync + Send,
{
    let addr = SocketAddr::new(args.bind, args.port);
    let listener = std::net::TcpListener::bind(addr)
        .with_context(|| format!("cannot listen on {addr} (is another server on that port? try --port)"))?;
    let bound = listener.local_addr().context("the server has no address")?;
    let app = Arc::new(App::new(world, name, source, live, args.seed));
    let stop = Arc::clone(&app.stop);
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::new(AtomicBool::new(false)))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&stop)))
            .context("cannot handle SIGINT/SIGTERM")?;
    }
    // Standard output is the report at the end; the address goes to
    // standard error now, so that a script can wait for it.
    eprintln!("asad serve: {} on http://{bound}/ (Ctrl-C stops)", app.name);
    let streams = AtomicUsize::new(0);
    let open = AtomicUsize::new(0);
    let handler = |req: Request, conn: &mut std::net::TcpStream| handle(&app, req, conn, &streams);
    std::thread::scope(|scope| {
        let bg = Arc::clone(&app);
        let steps_per_second = args.steps_per_second;
        // The exact solution only measures progress: it gets at most
        // TRUTH_LIMIT, so that serving a big world does not take the
        // machine's memory for a figure on the page.
        scope.spawn(move || bg.background(limit.min(TRUTH_LIMIT), steps_per_second));
        http::serve(scope, &listener, &stop, &open, MAX_BODY, &handler);
    });
    Ok(format!("asad serve: stopped ({})\n", app.name))
}

/// A JSON response with `status` (always a Content-Length, never chunked:
/// simpler for small clients).
fn json_response(status: u16, v: &Value) -> Response {
    Response {
        status,
        content_type: "application/json",
        cache: "no-store",
        body: serde_json::to_vec(v).expect("JSON values serialise"),
        allow: None,
    }
}

fn refuse(r: &Refusal) -> Response {
    json_response(r.status, &json!({"error": r.message, "status": r.status}))
}

/// Answers one request. Nothing here panics on a request: every way a
/// request can be wrong is a 4xx with a JSON error.
fn handle<D: Distance>(
    app: &App<D>,
    req: Request,
    conn: &mut std::net::TcpStream,
    streams: &AtomicUsize,
) -> Handled
where
    Table<D>: Sync + Send,
{
    let url = req.target.as_str();
    let (path, query) = url.split_once('?').unwrap_or((url, ""));
    let method = req.method.as_str();
    let response = match (method, path) {
        ("GET", "/" | "/index.html") => Ok(page(INDEX_HTML, "text/html; charset=utf-8")),
        ("GET", "/app.js") => Ok(page(APP_JS, "text/javascript; charset=utf-8")),
        ("GET", "/style.css") => Ok(page(STYLE_CSS, "text/css; charset=utf-8")),
        ("GET", "/api/events") => {
            events(app, conn, streams);
            return Handled::Streamed;
        }
        ("GET", p) if p.starts_with("/api/") => get(app, &p[5..], query).map(|v| json_response(200, &v)),
        ("POST", "/api/next") => body(&req.body)
            .and_then(|b| post_next(app, &b))
            .map(|v| json_response(200, &v)),
        ("POST", "/api/change") => body(&req.body)
            .and_then(|b| app.change(&b))
            .map(|v| json_response(200, &v)),
        _ => Err(match allowed(path) {
            Some(allow) => Refusal {
                status: 405,
                message: format!("{} is not allowed on {path}: it takes {allow}", clip_path(method)),
            },
            None => Refusal {
                status: 404,
                message: format!("no such page or endpoint: {}", clip_path(path)),
            },
        }),
    };
    let mut response = response.unwrap_or_else(|r| refuse(&r));
    if response.status == 405 {
        response.allow = allowed(path);
    }
    Handled::Respond(response)
}

/// The methods a path that exists takes (`None`: no such path). Every
/// page and endpoint is here, so that a wrong method on any of them is a
/// 405, not a 404 that says it does not exist.
fn allowed(path: &str) -> Option<&'static str> {
    match path {
        "/" | "/index.html" | "/app.js" | "/style.css" => Some("GET"),
        "/api/world" | "/api/status" | "/api/route" | "/api/distances" | "/api/pick" | "/api/events" => {
            Some("GET")
        }
        "/api/next" => Some("GET, POST"),
        "/api/change" => Some("POST"),
        _ => None,
    }
}

fn clip_path(p: &str) -> String {
    p.chars().take(100).collect()
}

fn page(text: &'static str, kind: &'static str) -> Response {
    Response {
        status: 200,
        content_type: kind,
        cache: "no-cache",
        body: text.as_bytes().to_vec(),
        allow: None,
    }
}

/// The request body (at most [`MAX_BODY`] bytes: the server refuses more
/// with a 413 before reading it), as JSON.
fn body(bytes: &[u8]) -> std::result::Result<Value, Refusal> {
    serde_json::from_slice(bytes).map_err(|e| bad(format!("the body is not JSON: {e}")))
}

/// Decoded query parameters (`a=1&b=x%2Cy`); the last of a repeated name.
fn params(query: &str) -> std::result::Result<Vec<(String, String)>, Refusal> {
    query
        .split('&')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (k, v) = p.split_once('=').unwrap_or((p, ""));
            Ok((decode(k)?, decode(v)?))
        })
        .collect()
}

/// Percent-decoding (`+` is a space).
fn decode(s: &str) -> std::result::Result<String, Refusal> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'%' => {
                let hex = b
                    .get(i + 1..i + 3)
                    .and_then(|h| std::str::from_utf8(h).ok())
                    .and_then(|h| u8::from_str_radix(h, 16).ok())
                    .ok_or_else(|| bad("bad percent-encoding in the query"))?;
                out.push(hex);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).map_err(|_| bad("the query is not UTF-8"))
}

/// The GET endpoints under /api/.
fn get<D: Distance>(app: &App<D>, endpoint: &str, query: &str) -> Answer
where
    Table<D>: Sync,
{
    let q = params(query)?;
    let param = |name: &str| {
        q.iter()
            .rev()
            .find(|(k, _)| k == name)
            .map(|(_, v)| Value::String(v.clone()))
    };
    match endpoint {
        "world" => return Ok((*app.world()).clone()),
        "change" => {
            return Err(Refusal {
                status: 405,
                message: "GET is not allowed on /api/change: POST a change".into(),
            });
        }
        "status" => return Ok(serde_json::to_value(app.status()).expect("status serialises")),
        _ => {}
    }
    // One read of the world for the states' checks and the answer, so that
    // a change waits for both. Nothing under it reads the world again (a
    // second read could wait behind a change waiting for this one).
    let world = app.world.read();
    let state = |name: &str| app.state(&world, name, param(name).as_ref());
    match endpoint {
        "next" => Ok(app.next(&world, state("from")?, state("goal")?)),
        "route" => Ok(app.route(&world, state("from")?, state("goal")?)),
        "distances" => Ok(app.distances(&world, state("from")?)),
        "pick" => {
            let num = |name: &str| -> std::result::Result<f64, Refusal> {
                match param(name) {
                    Some(Value::String(s)) => s
                        .parse::<f64>()
                        .map_err(|_| bad(format!("'{name}' must be a number, not '{}'", clip_path(&s)))),
                    _ => Err(bad(format!("missing '{name}'"))),
                }
            };
            app.pick(&world, num("x")?, num("y")?, state("from")?)
        }
        _ => Err(Refusal {
            status: 404,
            message: format!("no such endpoint: /api/{}", clip_path(endpoint)),
        }),
    }
}

/// POST /api/next: one query `{"from": …, "goal": …}` or a batch
/// `{"queries": [{"from": …, "goal": …}, …]}` (at most [`app::MAX_BATCH`]).
fn post_next<D: Distance>(app: &App<D>, body: &Value) -> Answer
where
    Table<D>: Sync,
{
    // One read of the world for a whole batch: its states are checked
    // and answered in the same world.
    let world = app.world.read();
    let one = |q: &Value| -> Answer {
        if !q.is_object() {
            return Err(bad("a query is an object {\"from\": …, \"goal\": …}"));
        }
        Ok(app.next(
            &world,
            app.state(&world, "from", q.get("from"))?,
            app.state(&world, "goal", q.get("goal"))?,
        ))
    };
    match body.get("queries") {
        None => one(body),
        Some(Value::Array(qs)) if qs.len() > app::MAX_BATCH => Err(Refusal {
            status: 413,
            message: format!(
                "{} queries, more than the {} one request may hold",
                qs.len(),
                app::MAX_BATCH
            ),
        }),
        Some(Value::Array(qs)) => {
            let answers = qs
                .iter()
                .enumerate()
                .map(|(i, q)| {
                    one(q).map_err(|r| Refusal {
                        status: r.status,
                        message: format!("query {i}: {}", r.message),
                    })
                })
                .collect::<std::result::Result<Vec<_>, _>>()?;
            Ok(json!({"answers": answers}))
        }
        Some(_) => Err(bad("'queries' must be an array")),
    }
}

/// GET /api/events: server-sent events, one `progress` event per change of
/// the status, a comment every few seconds to keep the connection. The
/// connection's own thread writes them until the client goes away, which
/// it watches for between writes.
fn events<D: Distance>(app: &App<D>, out: &mut std::net::TcpStream, streams: &AtomicUsize)
where
    Table<D>: Sync,
{
    if streams.fetch_add(1, Ordering::SeqCst) >= MAX_STREAMS {
        streams.fetch_sub(1, Ordering::SeqCst);
        let r = Refusal {
            status: 503,
            message: format!("{MAX_STREAMS} event streams are open already"),
        };
        let _ = http::write_response(out, &refuse(&r), false);
        return;
    }
    let head = b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n";
    let mut ok = out.write_all(head).is_ok();
    let mut seen = u64::MAX;
    let mut quiet = 0u32;
    while ok && !app.stop.load(Ordering::SeqCst) {
        let s = app.status();
        let msg = if s.version != seen {
            seen = s.version;
            quiet = 0;
            let data = serde_json::to_string(&s).expect("status serialises");
            Some(format!("event: progress\ndata: {data}\n\n"))
        } else {
            quiet += 1;
            quiet.is_multiple_of(25).then(|| ": keep-alive\n\n".to_string())
        };
        if let Some(m) = msg {
            ok = out.write_all(m.as_bytes()).is_ok() && out.flush().is_ok();
        }
        // Not a sleep: a client that closes is seen at once. A write to it
        // fails only at a keep-alive seconds later, and until then its
        // place among the MAX_STREAMS stayed taken.
        if ok && http::gone_within(out, Duration::from_millis(200)) {
            break;
        }
    }
    streams.fetch_sub(1, Ordering::SeqCst);
}
