//! End-to-end: `run --live` streams the run to a Foxglove WebSocket client on loopback: a plain
//! WebSocket client speaking Foxglove's protocol (`foxglove.sdk.v1`) sees the trace's channels
//! advertised, subscribes, and receives camera frames, probabilities and the case on view while
//! the case runs.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;

fn package_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
        .into()
}

#[test]
fn a_live_run_streams_its_channels_to_a_websocket_client() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("live_view");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("walk.toml");
    // Long enough that the client joins while the case still runs.
    let script =
        common::walk_up("live-walk", 3, 5.0, 0.2).replace("duration = 3.0", "duration = 12.0");
    std::fs::write(&file, script).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(["run", file.to_str().unwrap(), "--live", "127.0.0.1:0"])
        .current_dir(package_dir())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut url = None;
    let mut line = String::new();
    while url.is_none() && stderr.read_line(&mut line).unwrap() > 0 {
        if let Some(rest) = line.trim().strip_prefix("live view: ") {
            url = rest.split_whitespace().next().map(str::to_owned);
        }
        line.clear();
    }
    let url = url.expect("no `live view:` line on stderr");
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    // Drain the rest of stderr so the run never blocks on a full pipe.
    std::thread::Builder::new()
        .name("run-stderr".to_owned())
        .spawn(move || for _ in stderr.lines() {})
        .unwrap();

    let mut request = url.as_str().into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut socket, response) = tungstenite::connect(request).unwrap();
    assert_eq!(
        response.headers()["Sec-WebSocket-Protocol"],
        "foxglove.sdk.v1"
    );
    if let tungstenite::stream::MaybeTlsStream::Plain(stream) = socket.get_ref() {
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
    }
    let mut topics: BTreeMap<u64, String> = BTreeMap::new();
    let mut received: BTreeMap<String, Value> = BTreeMap::new();
    let wanted: BTreeSet<&str> = ["/camera/image", "/intent/probability", "/run/frame"].into();
    let deadline = Instant::now() + Duration::from_secs(90);
    while Instant::now() < deadline && !wanted.iter().all(|t| received.contains_key(*t)) {
        let message = match socket.read() {
            Ok(message) => message,
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                continue;
            }
            Err(e) => {
                panic!("the live view closed before sending {wanted:?}: {e} (got {received:?})")
            }
        };
        match message {
            Message::Text(text) => {
                let op: Value = serde_json::from_str(&text).unwrap();
                if op["op"] == "advertise" {
                    let mut subscriptions = Vec::new();
                    for channel in op["channels"].as_array().unwrap() {
                        let id = channel["id"].as_u64().unwrap();
                        topics.insert(id, channel["topic"].as_str().unwrap().to_owned());
                        subscriptions.push(json!({"id": id, "channelId": id}));
                    }
                    let subscribe = json!({"op": "subscribe", "subscriptions": subscriptions});
                    socket.send(Message::text(subscribe.to_string())).unwrap();
                }
            }
            Message::Binary(bytes) if bytes.first() == Some(&1) => {
                // Message data: opcode, u32 subscription id, u64 log time, payload.
                let id = u64::from(u32::from_le_bytes(bytes[1..5].try_into().unwrap()));
                let payload: Value = serde_json::from_slice(&bytes[13..]).unwrap();
                if let Some(topic) = topics.get(&id) {
                    received.entry(topic.clone()).or_insert(payload);
                }
            }
            _ => {}
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    let missing: Vec<&&str> = wanted
        .iter()
        .filter(|t| !received.contains_key(**t))
        .collect();
    assert!(
        missing.is_empty(),
        "no data on {missing:?}; advertised {topics:?}"
    );
    assert_eq!(received["/camera/image"]["encoding"], "rgb8");
    assert_eq!(received["/run/frame"]["case"], "live-walk");
    assert!(
        topics.values().any(|t| t == "/camera/annotations"),
        "{topics:?}"
    );
}
