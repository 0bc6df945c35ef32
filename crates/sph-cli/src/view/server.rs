//! The HTTP side of `sph view`: the embedded page, and a WebSocket per open tab.
//!
//! Hand-rolled on `std::net` (one thread per connection; a page opens two), because the
//! server has four routes and must never hold up the solver: no async runtime is needed.
//! Malformed requests get a 400 and a closed connection, never a stopped simulation.

use super::{Control, Field, Shared};
use anyhow::{Context, Result};
use std::io::{ErrorKind, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use tungstenite::{Message, WebSocket};

const INDEX_HTML: &str = include_str!("index.html");
const VIEWER_JS: &str = include_str!("viewer.js");
const FONT: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");

/// Open WebSockets at most; more get a 503 (each streams whole frames).
const MAX_PAGES: usize = 16;
/// A request head larger than this is refused.
const MAX_HEAD_BYTES: usize = 16 * 1024;

/// Accepts connections until [`Shared::stop`] is set or Ctrl-C; each is served on a thread.
pub(crate) fn serve(listener: TcpListener, shared: Arc<Shared>) -> Result<()> {
    listener
        .set_nonblocking(true)
        .context("cannot configure the server socket")?;
    while !shared.stop.load(Ordering::SeqCst) && !crate::run::interrupted() {
        match listener.accept() {
            Ok((stream, _)) => {
                let shared = shared.clone();
                let spawned = std::thread::Builder::new()
                    .name("sph-view-connection".into())
                    .spawn(move || {
                        // A failing connection (a closed tab, a bad request) ends only itself.
                        let _ = connection(stream, &shared);
                    });
                if let Err(e) = spawned {
                    eprintln!("sph view: cannot serve a connection: {e}");
                }
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => {
                // Out of file descriptors and the like: wait and go on serving.
                eprintln!("sph view: cannot accept a connection: {e}");
                std::thread::sleep(Duration::from_millis(200));
            }
        }
    }
    Ok(())
}

/// The request line and headers that matter here.
struct Head {
    method: String,
    path: String,
    upgrade: bool,
    length: usize,
}

/// Peeks at the request head without consuming it (a WebSocket handshake reads it again).
fn peek_head(stream: &TcpStream) -> std::result::Result<Option<Head>, &'static str> {
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut buf = vec![0u8; MAX_HEAD_BYTES];
    loop {
        let n = match stream.peek(&mut buf) {
            Ok(0) => return Ok(None),
            Ok(n) => n,
            Err(_) => return Ok(None),
        };
        let mut headers = [httparse::EMPTY_HEADER; 64];
        let mut request = httparse::Request::new(&mut headers);
        match request.parse(&buf[..n]) {
            Ok(httparse::Status::Complete(length)) => {
                let upgrade = request.headers.iter().any(|h| {
                    h.name.eq_ignore_ascii_case("upgrade")
                        && String::from_utf8_lossy(h.value).eq_ignore_ascii_case("websocket")
                });
                return Ok(Some(Head {
                    method: request.method.unwrap_or("").to_owned(),
                    path: request.path.unwrap_or("/").to_owned(),
                    upgrade,
                    length,
                }));
            }
            Ok(httparse::Status::Partial) if n == buf.len() => {
                return Err("request head too large");
            }
            Ok(httparse::Status::Partial) => {
                if Instant::now() > deadline {
                    return Err("incomplete request");
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(_) => return Err("malformed request"),
        }
    }
}

fn respond(stream: &mut TcpStream, status: &str, kind: &str, body: &[u8]) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\n\
         Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    stream.write_all(body)?;
    stream.flush()
}

fn connection(mut stream: TcpStream, shared: &Shared) -> Result<()> {
    let pages = &shared.pages;
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(Duration::from_secs(5)))?;
    stream.set_write_timeout(Some(Duration::from_secs(10)))?;
    let _ = stream.set_nodelay(true);
    let head = match peek_head(&stream) {
        Ok(Some(head)) => head,
        Ok(None) => return Ok(()),
        Err(why) => {
            return Ok(respond(
                &mut stream,
                "400 Bad Request",
                "text/plain",
                why.as_bytes(),
            )?);
        }
    };
    let path = head.path.split('?').next().unwrap_or("/");
    if head.method != "GET" {
        return Ok(refuse(
            &mut stream,
            &head,
            "405 Method Not Allowed",
            "only GET",
        )?);
    }
    if path == "/ws" {
        if !head.upgrade {
            return Ok(refuse(
                &mut stream,
                &head,
                "400 Bad Request",
                "/ws is a WebSocket",
            )?);
        }
        if pages.fetch_add(1, Ordering::SeqCst) >= MAX_PAGES {
            pages.fetch_sub(1, Ordering::SeqCst);
            return Ok(refuse(
                &mut stream,
                &head,
                "503 Service Unavailable",
                "too many open pages",
            )?);
        }
        let result = page(stream, shared);
        pages.fetch_sub(1, Ordering::SeqCst);
        return result;
    }
    consume(&mut stream, head.length)?;
    let (status, kind, body): (&str, &str, &[u8]) = match path {
        "/" | "/index.html" => ("200 OK", "text/html; charset=utf-8", INDEX_HTML.as_bytes()),
        "/viewer.js" => (
            "200 OK",
            "text/javascript; charset=utf-8",
            VIEWER_JS.as_bytes(),
        ),
        "/font.ttf" => ("200 OK", "font/ttf", FONT),
        _ => ("404 Not Found", "text/plain", b"not found"),
    };
    Ok(respond(&mut stream, status, kind, body)?)
}

/// Reads the peeked request head and answers it with `status` and `why` as plain text.
fn refuse(stream: &mut TcpStream, head: &Head, status: &str, why: &str) -> std::io::Result<()> {
    consume(stream, head.length)?;
    respond(stream, status, "text/plain", why.as_bytes())
}

/// Reads the request head that was only peeked at.
fn consume(stream: &mut TcpStream, length: usize) -> std::io::Result<()> {
    let mut head = vec![0u8; length];
    stream.read_exact(&mut head)
}

/// A command from the page (`{"cmd":"ready"}`, `{"cmd":"field","name":"pressure"}`, ...).
#[derive(serde::Deserialize)]
struct Command {
    cmd: String,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    frame: Option<usize>,
}

fn is_timeout(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(io)
        if matches!(io.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut))
}

/// One open tab: the hello, then frames as the page asks for them, until it closes.
fn page(stream: TcpStream, shared: &Shared) -> Result<()> {
    let mut socket = tungstenite::accept(stream).map_err(|e| anyhow::anyhow!("{e}"))?;
    let hello = serde_json::to_string(&shared.hello)?;
    send(&mut socket, shared, Message::text(hello))?;
    let live = shared.series.is_empty();
    let mut field = Field::Speed;
    let mut ready = true;
    let mut sent = 0u64; // number of the last live state sent
    let mut seen_status = 0u64;
    let mut wanted: Option<usize> = None; // playback: the frame asked for
    let mut current: Option<usize> = None; // playback: the frame last sent
    while !shared.stop.load(Ordering::SeqCst) && !crate::run::interrupted() {
        // Few wake-ups: a page that is drawing is waited for on its socket, a page that is
        // ready on the next published state (below); either way ~20 times a second at most
        // beyond the frames themselves.
        let wait = if ready && live { 1 } else { 50 };
        socket
            .get_mut()
            .set_read_timeout(Some(Duration::from_millis(wait)))?;
        match socket.read() {
            Ok(Message::Text(text)) => match serde_json::from_str::<Command>(text.as_str()) {
                Ok(command) => match command.cmd.as_str() {
                    "ready" => ready = true,
                    "field" => {
                        if let Some(f) = command.name.as_deref().and_then(Field::from_name) {
                            field = f;
                            sent = sent.saturating_sub(1); // resend the newest in the new colours
                            wanted = wanted.or(current);
                        }
                    }
                    "seek" => wanted = command.frame,
                    "pause" => control(shared, Control::Pause),
                    "resume" => control(shared, Control::Resume),
                    "step" => control(shared, Control::Step),
                    "restart" => control(shared, Control::Restart),
                    _ => status(
                        &mut socket,
                        shared,
                        &format!("unknown command {}", command.cmd),
                    )?,
                },
                Err(e) => status(&mut socket, shared, &format!("bad command: {e}"))?,
            },
            Ok(Message::Close(_)) => break,
            Ok(_) => {}
            Err(e) if is_timeout(&e) => {}
            Err(_) => break,
        }
        if let Some((number, text)) = shared.status_after(seen_status) {
            seen_status = number;
            status(&mut socket, shared, &text)?;
        }
        if !ready {
            continue;
        }
        if live {
            if let Some((number, frame)) = shared.newer_than(sent, Duration::from_millis(50)) {
                send(&mut socket, shared, Message::binary(frame.encode(field)))?;
                sent = number;
                ready = false;
            }
        } else if let Some(index) = wanted.take() {
            match super::playback_frame(shared, index) {
                Ok(frame) => {
                    send(&mut socket, shared, Message::binary(frame.encode(field)))?;
                    current = Some(index);
                    ready = false;
                }
                Err(e) => status(&mut socket, shared, &format!("{e:#}"))?,
            }
        }
    }
    let _ = socket.close(None);
    let _ = socket.flush();
    Ok(())
}

fn control(shared: &Shared, control: Control) {
    // Playback has no solver listening: nothing to control.
    let _ = shared.controls.send(control);
}

fn status(socket: &mut WebSocket<TcpStream>, shared: &Shared, text: &str) -> Result<()> {
    let message = serde_json::json!({ "type": "status", "text": text }).to_string();
    send(socket, shared, Message::text(message))
}

fn send(socket: &mut WebSocket<TcpStream>, shared: &Shared, message: Message) -> Result<()> {
    let bytes = message.len() as u64;
    socket.send(message)?;
    shared.bytes_sent.fetch_add(bytes, Ordering::Relaxed);
    Ok(())
}
