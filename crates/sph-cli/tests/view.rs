//! `sph view`: the page's server, its WebSocket stream and controls, and (where Chromium is
//! installed) the page itself in a real headless browser.
//!
//! The browser tests drive Chromium over the DevTools protocol (a WebSocket, spoken here with
//! the same `tungstenite` the server uses). Without Chromium they print `SKIPPED` and pass,
//! unless `SPH_REQUIRE_BROWSER=1` (set by `.ci/run` once it installed Chromium), when they fail.

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::{Message, WebSocket};

/// A running `sph view` and the address it serves on; killed when dropped.
struct Served {
    child: Child,
    host: String,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn view(args: &[&str]) -> Served {
    let child = Command::new(env!("CARGO_BIN_EXE_sph"))
        .arg("view")
        .args(args)
        .args(["--port", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("sph starts");
    let mut served = Served {
        child,
        host: String::new(),
    };
    let stdout = served.child.stdout.take().expect("piped stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let line = rx
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .expect("sph view prints its URL");
        if let Some(url) = line.split_whitespace().find(|w| w.starts_with("http://")) {
            served.host = url
                .trim_start_matches("http://")
                .trim_end_matches('/')
                .to_owned();
            return served;
        }
    }
}

/// One raw HTTP request; the status code and the body.
fn request(host: &str, raw: &str) -> (u16, Vec<u8>) {
    let mut stream = TcpStream::connect(host).expect("the server accepts");
    stream.set_read_timeout(Some(Duration::from_secs(10))).ok();
    stream.write_all(raw.as_bytes()).expect("request sent");
    let mut response = Vec::new();
    let _ = stream.read_to_end(&mut response);
    let text = String::from_utf8_lossy(&response);
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let body = match response.windows(4).position(|w| w == b"\r\n\r\n") {
        Some(k) => response[k + 4..].to_vec(),
        None => Vec::new(),
    };
    (status, body)
}

fn get(host: &str, path: &str) -> (u16, Vec<u8>) {
    request(
        host,
        &format!("GET {path} HTTP/1.1\r\nHost: {host}\r\n\r\n"),
    )
}

#[test]
fn the_server_serves_the_page_and_refuses_bad_requests_without_stopping() {
    let served = view(&["paper/case1_block", "--threads", "1"]);
    let host = &served.host;
    let (status, page) = get(host, "/");
    assert_eq!(status, 200);
    let page = String::from_utf8(page).expect("utf-8 page");
    assert!(page.contains("<canvas") && page.contains("/viewer.js"));
    let (status, js) = get(host, "/viewer.js");
    assert_eq!(status, 200);
    assert!(String::from_utf8_lossy(&js).contains("webgl2"));
    let (status, font) = get(host, "/font.ttf");
    assert_eq!(status, 200);
    assert!(font.len() > 100_000, "the embedded font is served");
    assert_eq!(get(host, "/nope").0, 404);
    assert_eq!(
        get(host, "/ws").0,
        400,
        "a WebSocket route without the upgrade"
    );
    assert_eq!(
        request(host, &format!("POST / HTTP/1.1\r\nHost: {host}\r\n\r\n")).0,
        405
    );
    assert_eq!(request(host, "NOT HTTP AT ALL\r\n\r\n").0, 400);
    // A client that connects and says nothing, then one that hangs up mid-request.
    drop(TcpStream::connect(host.as_str()));
    {
        let mut s = TcpStream::connect(host.as_str()).expect("accepts");
        let _ = s.write_all(b"GET / HT");
    }
    assert_eq!(get(host, "/").0, 200, "still serving after bad requests");
}

/// A WebSocket to `sph view` with a read timeout.
fn socket(host: &str) -> WebSocket<TcpStream> {
    let stream = TcpStream::connect(host).expect("connects");
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .expect("timeout");
    let (socket, _) = tungstenite::client(format!("ws://{host}/ws"), stream).expect("handshake");
    socket
}

fn send(socket: &mut WebSocket<TcpStream>, message: Value) {
    socket
        .send(Message::text(message.to_string()))
        .expect("command sent");
}

/// The next frame (asking for it), skipping status messages (returned separately).
fn next_frame(
    socket: &mut WebSocket<TcpStream>,
    statuses: &mut Vec<String>,
) -> (sph_cli::view::FrameHeader, usize) {
    send(socket, json!({"cmd": "ready"}));
    loop {
        match socket.read().expect("a message") {
            Message::Binary(bytes) => {
                let header = sph_cli::view::FrameHeader::parse(&bytes).expect("a whole frame");
                return (header, bytes.len());
            }
            Message::Text(text) => {
                let m: Value = serde_json::from_str(text.as_str()).expect("JSON");
                if m["type"] == "status" {
                    statuses.push(m["text"].as_str().unwrap_or_default().to_owned());
                }
            }
            _ => {}
        }
    }
}

#[test]
fn the_stream_carries_whole_frames_and_obeys_the_controls() {
    let served = view(&["paper/case1_block", "--threads", "1"]);
    let mut ws = socket(&served.host);
    let hello: Value = match ws.read().expect("hello") {
        Message::Text(t) => serde_json::from_str(t.as_str()).expect("JSON hello"),
        other => panic!("the first message is the hello, got {other:?}"),
    };
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["mode"], "live");
    let particles = hello["particles"].as_u64().expect("particles") as usize;
    assert_eq!(particles, 1000);
    let mut statuses = Vec::new();
    let (first, length) = next_frame(&mut ws, &mut statuses);
    assert_eq!(first.particles, particles);
    assert_eq!(length, sph_cli::view::HEADER_BYTES + 8 * particles);
    // The solver runs on its own: later frames are later states.
    let mut later = first;
    for _ in 0..50 {
        later = next_frame(&mut ws, &mut statuses).0;
        if later.step > first.step + 5.0 {
            break;
        }
    }
    assert!(later.step > first.step && later.time > first.time);

    // Pause: the state stops changing.
    send(&mut ws, json!({"cmd": "pause"}));
    let paused = (0..100)
        .map(|_| next_frame(&mut ws, &mut statuses).0)
        .find(|h| h.flags & sph_cli::view::PAUSED != 0)
        .expect("a paused frame");
    std::thread::sleep(Duration::from_millis(300));
    let still = next_frame(&mut ws, &mut statuses).0;
    assert_eq!(still.step, paused.step, "no steps while paused");
    // One step.
    send(&mut ws, json!({"cmd": "step"}));
    let stepped = (0..100)
        .map(|_| next_frame(&mut ws, &mut statuses).0)
        .find(|h| h.step != paused.step)
        .expect("the step arrives");
    assert_eq!(stepped.step, paused.step + 1.0);
    // Another colour field, and a bad command that changes nothing.
    send(&mut ws, json!({"cmd": "field", "name": "pressure"}));
    ws.send(Message::text("{not json")).expect("sent");
    send(&mut ws, json!({"cmd": "fly"}));
    let coloured = (0..100)
        .map(|_| next_frame(&mut ws, &mut statuses).0)
        .find(|h| h.field == 1)
        .expect("a frame coloured by pressure");
    assert_eq!(coloured.step, stepped.step);
    // Resume, then restart: back to the start.
    send(&mut ws, json!({"cmd": "resume"}));
    let resumed = (0..200)
        .map(|_| next_frame(&mut ws, &mut statuses).0)
        .find(|h| h.step > stepped.step + 2.0)
        .expect("steps again after resume");
    send(&mut ws, json!({"cmd": "restart"}));
    (0..200)
        .map(|_| next_frame(&mut ws, &mut statuses).0)
        .find(|h| h.step < resumed.step)
        .expect("a frame after the restart");
    assert!(statuses.iter().any(|s| s.contains("bad command")));
    assert!(statuses.iter().any(|s| s.contains("unknown command fly")));
    assert!(statuses.iter().any(|s| s.contains("restarted")));
}

#[test]
fn a_busy_port_is_a_clear_error() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("a port");
    let port = taken.local_addr().expect("addr").port().to_string();
    let output = Command::new(env!("CARGO_BIN_EXE_sph"))
        .args(["view", "paper/case1_block", "--port", &port])
        .output()
        .expect("runs");
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("is in use") && stderr.contains("--port"),
        "{stderr}"
    );
}

#[test]
fn exit_at_end_runs_the_steps_and_reports_the_rate() {
    let output = Command::new(env!("CARGO_BIN_EXE_sph"))
        .args([
            "view",
            "paper/case1_block",
            "--port",
            "0",
            "--steps",
            "40",
            "--exit-at-end",
            "--threads",
            "1",
        ])
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{stdout}");
    assert!(stdout.contains("40 steps in"), "{stdout}");
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_the_server_and_the_simulation() {
    let mut served = view(&["paper/case1_block", "--threads", "1"]);
    assert_eq!(get(&served.host, "/").0, 200);
    let status = Command::new("kill")
        .args(["-INT", &served.child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(20);
    let code = loop {
        if let Some(status) = served.child.try_wait().expect("wait") {
            break status.code();
        }
        assert!(Instant::now() < deadline, "sph view did not stop on Ctrl-C");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(code, Some(130));
}

// ---- The page in a real browser.

/// A process killed when dropped (so that a failing assertion leaves no browser behind).
struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Chromium driven over the DevTools protocol.
struct Browser {
    _child: KillOnDrop,
    socket: WebSocket<TcpStream>,
    next_id: u64,
    /// Console errors and uncaught exceptions the page reported.
    errors: Vec<String>,
    _profile: tempfile::TempDir,
}

fn chromium() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("SPH_CHROMIUM") {
        return Some(PathBuf::from(path));
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |dir| dir.join(name)))
        .find(|p| p.is_file())
}

/// Chromium, or `None` after a loud SKIPPED (a failure where CI installed it).
fn browser_or_skip(test: &str) -> Option<PathBuf> {
    let found = chromium();
    if found.is_none() {
        assert!(
            std::env::var("SPH_REQUIRE_BROWSER").as_deref() != Ok("1"),
            "SPH_REQUIRE_BROWSER=1 but no chromium on PATH (or SPH_CHROMIUM)"
        );
        eprintln!(
            "SKIPPED {test}: no Chromium here (install Debian's `chromium`, or set SPH_CHROMIUM)"
        );
    }
    found
}

impl Browser {
    fn launch(binary: &Path) -> Browser {
        let profile = tempfile::tempdir().expect("profile dir");
        let child = KillOnDrop(
            Command::new(binary)
                .args([
                    "--headless=new",
                    "--no-sandbox",
                    "--disable-gpu",
                    "--use-gl=swiftshader",
                    "--enable-unsafe-swiftshader",
                    "--no-first-run",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                    "--window-size=1000,700",
                    "--remote-debugging-port=0",
                ])
                .arg(format!("--user-data-dir={}", profile.path().display()))
                .arg("about:blank")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("chromium starts"),
        );
        // Chromium writes its DevTools port into the profile once it listens.
        let port_file = profile.path().join("DevToolsActivePort");
        let deadline = Instant::now() + Duration::from_secs(60);
        let port = loop {
            if let Ok(text) = std::fs::read_to_string(&port_file)
                && let Some(port) = text
                    .lines()
                    .next()
                    .and_then(|l| l.trim().parse::<u16>().ok())
            {
                break port;
            }
            assert!(Instant::now() < deadline, "chromium did not open DevTools");
            std::thread::sleep(Duration::from_millis(100));
        };
        let devtools = format!("127.0.0.1:{port}");
        let target = loop {
            let (_, body) = get(&devtools, "/json/list");
            let targets: Value = serde_json::from_slice(&body).unwrap_or(Value::Null);
            let page = targets.as_array().and_then(|t| {
                t.iter()
                    .find(|t| t["type"] == "page")
                    .and_then(|t| t["webSocketDebuggerUrl"].as_str().map(str::to_owned))
            });
            if let Some(url) = page {
                break url;
            }
            assert!(Instant::now() < deadline, "chromium has no page");
            std::thread::sleep(Duration::from_millis(100));
        };
        let stream = TcpStream::connect(&devtools).expect("DevTools accepts");
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .expect("timeout");
        let (socket, _) = tungstenite::client(target.as_str(), stream).expect("DevTools socket");
        let mut browser = Browser {
            _child: child,
            socket,
            next_id: 0,
            errors: Vec::new(),
            _profile: profile,
        };
        for domain in ["Runtime.enable", "Log.enable", "Page.enable"] {
            browser.call(domain, json!({}));
        }
        browser
    }

    /// Calls a DevTools method and returns its result, noting the errors reported meanwhile.
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let message = json!({"id": id, "method": method, "params": params});
        self.socket
            .send(Message::text(message.to_string()))
            .expect("DevTools call sent");
        loop {
            let reply = match self.socket.read().expect("a DevTools message") {
                Message::Text(text) => serde_json::from_str::<Value>(text.as_str()).expect("JSON"),
                _ => continue,
            };
            if reply["id"] == id {
                assert!(reply["error"].is_null(), "{method} failed: {reply}");
                return reply["result"].clone();
            }
            let params = &reply["params"];
            match reply["method"].as_str() {
                Some("Runtime.exceptionThrown") => {
                    self.errors.push(params["exceptionDetails"].to_string())
                }
                Some("Runtime.consoleAPICalled") if params["type"] == "error" => {
                    self.errors.push(params["args"].to_string())
                }
                Some("Log.entryAdded") if params["entry"]["level"] == "error" => {
                    self.errors.push(params["entry"]["text"].to_string())
                }
                _ => {}
            }
        }
    }

    /// Fails on any error the page noted itself or the console reported.
    fn assert_no_errors(&mut self) {
        let state = self.state();
        assert!(
            state["errors"].as_array().is_some_and(|e| e.is_empty()),
            "{state}"
        );
        assert!(self.errors.is_empty(), "console errors: {:?}", self.errors);
    }

    /// The page's `window.sphView` state.
    fn state(&mut self) -> Value {
        let result = self.call(
            "Runtime.evaluate",
            json!({"expression": "JSON.stringify(window.sphView || null)", "returnByValue": true}),
        );
        serde_json::from_str(result["result"]["value"].as_str().unwrap_or("null"))
            .unwrap_or_default()
    }

    fn click(&mut self, id: &str) {
        self.call(
            "Runtime.evaluate",
            json!({"expression": format!("document.getElementById('{id}').click()")}),
        );
    }

    /// Polls the page state until `done` holds (or fails after a minute).
    fn wait_for(&mut self, what: &str, done: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let state = self.state();
            if done(&state) {
                return state;
            }
            assert!(
                Instant::now() < deadline,
                "timed out waiting for {what}: {state}"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// The share of the page's middle that shows particles (saturated colours; the
    /// background, the box outline and the text are grey).
    fn particle_coverage(&mut self) -> f64 {
        let shot = self.call("Page.captureScreenshot", json!({"format": "png"}));
        let png = data_encoding::BASE64
            .decode(shot["data"].as_str().expect("screenshot data").as_bytes())
            .expect("base64");
        let image = image::load_from_memory(&png).expect("a PNG").to_rgb8();
        let (w, h) = image.dimensions();
        let (mut coloured, mut total) = (0u64, 0u64);
        for y in h * 15 / 100..h * 88 / 100 {
            for x in w * 20 / 100..w * 80 / 100 {
                let p = image.get_pixel(x, y).0;
                let spread = p.iter().max().unwrap_or(&0) - p.iter().min().unwrap_or(&0);
                coloured += (spread > 50) as u64;
                total += 1;
            }
        }
        coloured as f64 / total as f64
    }
}

fn number(state: &Value, key: &str) -> f64 {
    state[key].as_f64().unwrap_or(f64::NAN)
}

#[test]
fn the_page_shows_the_live_simulation_in_chromium() {
    let Some(binary) = browser_or_skip("the_page_shows_the_live_simulation_in_chromium") else {
        return;
    };
    let served = view(&["dam_break", "--threads", "1"]);
    let mut browser = Browser::launch(&binary);
    browser.call(
        "Page.navigate",
        json!({"url": format!("http://{}/", served.host)}),
    );
    let first = browser.wait_for("frames", |s| {
        s["frames"].as_u64().unwrap_or(0) >= 3 && s["drawn"].as_u64().unwrap_or(0) >= 1
    });
    assert_eq!(first["mode"], "live");
    assert_eq!(first["particles"], 8000);
    let t0 = number(&first, "time");
    let later = browser.wait_for("the simulated time to advance", |s| number(s, "time") > t0);
    assert!(number(&later, "time") > t0);
    let coverage = browser.particle_coverage();
    eprintln!(
        "particles cover {:.1} % of the middle of the page",
        coverage * 100.0
    );
    assert!(
        coverage > 0.01,
        "the screenshot shows particles over {:.2} % of the middle of the page",
        coverage * 100.0
    );
    // The page's own controls: pause, step, resume.
    browser.click("pause");
    let paused = browser.wait_for("the pause", |s| s["flags"].as_u64().unwrap_or(0) & 1 == 1);
    std::thread::sleep(Duration::from_millis(500));
    let still = browser.state();
    assert_eq!(still["step"], paused["step"], "paused means no steps");
    browser.click("step");
    let step = number(&paused, "step");
    browser.wait_for("one step", |s| number(s, "step") == step + 1.0);
    browser.click("pause"); // reads "Resume" now
    browser.wait_for("steps after resuming", |s| number(s, "step") > step + 1.0);
    browser.assert_no_errors();
    // Closing the tab leaves the simulation running and the server serving.
    drop(browser);
    assert_eq!(get(&served.host, "/").0, 200);
}

#[test]
fn the_page_plays_a_written_series_in_chromium() {
    let Some(binary) = browser_or_skip("the_page_plays_a_written_series_in_chromium") else {
        return;
    };
    let out = tempfile::tempdir().expect("temp dir");
    let run = Command::new(env!("CARGO_BIN_EXE_sph"))
        .args(["run", "paper/case1_block", "--steps", "60", "--every", "10"])
        .arg("--out")
        .arg(out.path())
        .arg("--quiet")
        .status()
        .expect("sph run");
    assert!(run.success());
    let dir = out.path().to_str().expect("utf-8 path");
    let served = view(&[dir]);
    let mut browser = Browser::launch(&binary);
    browser.call(
        "Page.navigate",
        json!({"url": format!("http://{}/", served.host)}),
    );
    let first = browser.wait_for("a frame", |s| s["frames"].as_u64().unwrap_or(0) >= 1);
    assert_eq!(first["mode"], "playback");
    let t0 = number(&first, "time");
    // It plays on by itself: later frames, later times (the series has 7 frames).
    let later = browser.wait_for("playback to advance", |s| {
        number(s, "frame") >= 3.0 && number(s, "time") > t0
    });
    assert!(number(&later, "time") > t0);
    let coverage = browser.particle_coverage();
    eprintln!(
        "particles cover {:.1} % of the middle of the page",
        coverage * 100.0
    );
    assert!(coverage > 0.01, "particles over {:.2} %", coverage * 100.0);
    // The slider seeks.
    browser.click("pause");
    browser.call(
        "Runtime.evaluate",
        json!({"expression": "(() => { const s = document.getElementById('slider'); s.value = '5'; s.dispatchEvent(new Event('input')); })()"}),
    );
    browser.wait_for("the seek", |s| number(s, "frame") == 5.0);
    browser.assert_no_errors();
}
