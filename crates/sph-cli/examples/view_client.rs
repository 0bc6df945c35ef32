//! A page without a browser: pulls `sph view`'s frames as fast as the server gives them, to
//! measure what streaming costs the solver (scripts/view_overhead.sh).
//!
//! `cargo run --release -p sph-cli --example view_client -- 127.0.0.1:8000`
//! prints the frames and megabytes received per second when the server closes.

use std::net::TcpStream;
use std::time::Instant;
use tungstenite::Message;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let host = std::env::args()
        .nth(1)
        .ok_or("usage: view_client HOST:PORT")?;
    let stream = TcpStream::connect(&host)?;
    let (mut socket, _) = tungstenite::client(format!("ws://{host}/ws"), stream)?;
    let start = Instant::now();
    let (mut frames, mut bytes) = (0u64, 0u64);
    loop {
        match socket.read() {
            Ok(Message::Binary(frame)) => {
                frames += 1;
                bytes += frame.len() as u64;
                socket.send(Message::text(r#"{"cmd":"ready"}"#))?;
            }
            Ok(Message::Close(_)) | Err(_) => break,
            Ok(_) => {}
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "view_client: {frames} frames in {seconds:.2} s ({:.1} frames/s, {:.2} MB/s)",
        frames as f64 / seconds,
        bytes as f64 / seconds / 1e6
    );
    Ok(())
}
