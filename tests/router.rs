//! Nodes on other hosts, safely: `hri-bench router` on loopback with certificates made here
//! (openssl): a peer without a certificate cannot connect, a peer that writes or reads a run's
//! keys it was not admitted for gets nothing through, and a run whose runner and external node
//! join through the router with `--bus-config` files runs and scores.

#![cfg(feature = "tls")]
#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use zenoh::Wait as _;

use common::package_dir;

fn out_dir(name: &str) -> PathBuf {
    common::out_dir("router", name)
}

fn openssl(dir: &Path, args: &[&str]) {
    let output = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    common::assert_succeeded(&output);
}

/// A CA, the router's certificate (for 127.0.0.1 and localhost) and one client certificate per
/// common name, all signed by the CA, EC P-256.
fn certificates(dir: &Path, names: &[&str]) {
    openssl(
        dir,
        &[
            "req",
            "-x509",
            "-newkey",
            "ec",
            "-pkeyopt",
            "ec_paramgen_curve:prime256v1",
            "-nodes",
            "-keyout",
            "ca.key",
            "-out",
            "ca.pem",
            "-days",
            "2",
            "-subj",
            "/CN=hri-bench test CA",
            "-addext",
            "basicConstraints=critical,CA:TRUE",
            "-addext",
            "keyUsage=critical,keyCertSign,cRLSign",
        ],
    );
    let mut all = vec!["router"];
    all.extend_from_slice(names);
    for name in all {
        openssl(
            dir,
            &[
                "req",
                "-newkey",
                "ec",
                "-pkeyopt",
                "ec_paramgen_curve:prime256v1",
                "-nodes",
                "-keyout",
                &format!("{name}.key"),
                "-out",
                &format!("{name}.csr"),
                "-subj",
                &format!("/CN={name}"),
            ],
        );
        let extensions = dir.join(format!("{name}.ext"));
        std::fs::write(
            &extensions,
            "subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth,clientAuth\n",
        )
        .unwrap();
        openssl(
            dir,
            &[
                "x509",
                "-req",
                "-in",
                &format!("{name}.csr"),
                "-CA",
                "ca.pem",
                "-CAkey",
                "ca.key",
                "-CAcreateserial",
                "-out",
                &format!("{name}.pem"),
                "-days",
                "2",
                "-extfile",
                &format!("{name}.ext"),
            ],
        );
    }
}

/// The router, admitting `allow` (COMMON_NAME=RUN_ID), on a free loopback port; returns it and
/// its endpoint once it accepts connections.
fn start_router(dir: &Path, allow: &[&str]) -> (Child, String) {
    let port = common::free_endpoint()
        .rsplit(':')
        .next()
        .unwrap()
        .to_owned();
    let endpoint = format!("tls/127.0.0.1:{port}");
    let mut command = Command::new(env!("CARGO_BIN_EXE_hri-bench"));
    command
        .args(["router", "--listen", &endpoint])
        .args([
            "--ca",
            "ca.pem",
            "--cert",
            "router.pem",
            "--key",
            "router.key",
        ])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(dir.join("router.stderr")).unwrap());
    for a in allow {
        command.args(["--allow", a]);
    }
    let router = command.spawn().unwrap();
    let started = Instant::now();
    while std::net::TcpStream::connect(format!("127.0.0.1:{port}")).is_err() {
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "the router did not listen: {}",
            std::fs::read_to_string(dir.join("router.stderr")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    (router, endpoint)
}

/// A client's Zenoh configuration file: through the router, with `name`'s certificate (none
/// when `None`).
fn client_file(dir: &Path, endpoint: &str, name: Option<&str>) -> PathBuf {
    let file = dir.join(format!("{}.json5", name.unwrap_or("anonymous")));
    let certificate = name.map_or(String::new(), |name| {
        let path = |ext: &str| dir.join(format!("{name}.{ext}")).display().to_string();
        format!(
            "enable_mtls: true, connect_certificate: {:?}, connect_private_key: {:?},",
            path("pem"),
            path("key")
        )
    });
    std::fs::write(
        &file,
        format!(
            "{{ mode: 'client', connect: {{ endpoints: ['{endpoint}'] }},
               transport: {{ link: {{ tls: {{ root_ca_certificate: {:?}, {certificate} }} }} }} }}",
            dir.join("ca.pem").display().to_string()
        ),
    )
    .unwrap();
    file
}

fn session(file: &Path) -> zenoh::Result<zenoh::Session> {
    let config = hri_bench::wire::bus::BusConfig {
        file: Some(file.to_path_buf()),
        ..Default::default()
    }
    .zenoh_config()
    .unwrap();
    zenoh::open(config).wait()
}

type Subscriber =
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

/// Puts `key` from `from` every 100 ms until `to` receives a sample or `limit` passes; whether it
/// did.
fn gets_through(from: &zenoh::Session, key: &str, to: &Subscriber, limit: Duration) -> bool {
    let started = Instant::now();
    while started.elapsed() < limit {
        from.put(key, "x").wait().unwrap();
        if to
            .recv_timeout(Duration::from_millis(100))
            .ok()
            .flatten()
            .is_some()
        {
            return true;
        }
    }
    false
}

struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_router_admits_certificates_to_their_runs_only() {
    let dir = out_dir("admission");
    certificates(&dir, &["runner-a", "node-a", "runner-b", "node-b"]);
    let (router, endpoint) = start_router(
        &dir,
        &[
            "runner-a=run-a",
            "node-a=run-a",
            "runner-b=run-b",
            "node-b=run-b",
        ],
    );
    let _router = KillOnDrop(router);

    // A peer without a certificate is refused at the handshake.
    let anonymous = session(&client_file(&dir, &endpoint, None));
    assert!(anonymous.is_err(), "a peer without a certificate connected");

    let open = |name: &str| session(&client_file(&dir, &endpoint, Some(name))).unwrap();
    let (runner_a, node_a, runner_b, node_b) = (
        open("runner-a"),
        open("node-a"),
        open("runner-b"),
        open("node-b"),
    );
    let on_a = runner_a.declare_subscriber("hri/run-a/**").wait().unwrap();
    let on_b = runner_b.declare_subscriber("hri/run-b/**").wait().unwrap();
    let limit = Duration::from_secs(10);
    // Admitted peers reach each other on their run's keys.
    assert!(gets_through(
        &node_a,
        "hri/run-a/intent/state",
        &on_a,
        limit
    ));
    assert!(gets_through(
        &node_b,
        "hri/run-b/intent/state",
        &on_b,
        limit
    ));
    // node-a may not write run b's keys: nothing arrives, while run b's own node still does.
    assert!(!gets_through(
        &node_a,
        "hri/run-b/intent/state",
        &on_b,
        Duration::from_secs(2)
    ));
    assert!(gets_through(
        &node_b,
        "hri/run-b/intent/state",
        &on_b,
        limit
    ));
    // Nor read them: its subscription on run b gets nothing of what run b's node writes.
    let spy = node_a.declare_subscriber("hri/run-b/**").wait().unwrap();
    assert!(!gets_through(
        &node_b,
        "hri/run-b/camera/info",
        &spy,
        Duration::from_secs(2)
    ));
    // Nor anything outside the bench's keys.
    let outside = runner_a.declare_subscriber("elsewhere/**").wait().unwrap();
    assert!(!gets_through(
        &node_a,
        "elsewhere/x",
        &outside,
        Duration::from_secs(2)
    ));
}

/// A run whose runner and external intent node both join through the router (TLS, their own
/// certificates, `--bus-config`) runs and scores; a node admitted for another run never joins
/// it, and the case fails naming the node that was not ready.
#[test]
fn a_run_joins_through_the_router_and_a_node_of_another_run_cannot() {
    let dir = out_dir("run");
    certificates(&dir, &["runner", "intent-node", "stranger"]);
    let (router, endpoint) =
        start_router(&dir, &["runner=lab", "intent-node=lab", "stranger=other"]);
    let _router = KillOnDrop(router);
    let scenario = dir.join("walk.toml");
    std::fs::write(&scenario, common::walk_up("tls-walk", 2, 4.0, 0.2)).unwrap();
    let runner_file = client_file(&dir, &endpoint, Some("runner"));
    let run = |node_name: &str, report: &str| {
        let node_file = client_file(&dir, &endpoint, Some(node_name));
        let runner = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
            .args(["run", scenario.to_str().unwrap(), "--external", "intent"])
            .args([
                "--bus-config",
                runner_file.to_str().unwrap(),
                "--run-id",
                "lab",
            ])
            .args([
                "--timeout",
                "8",
                "--report",
                dir.join(report).to_str().unwrap(),
            ])
            .current_dir(package_dir())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let node = KillOnDrop(
            Command::new(env!("CARGO_BIN_EXE_hri-bench"))
                .args([
                    "node",
                    "intent",
                    "--bus-config",
                    node_file.to_str().unwrap(),
                ])
                .args(["--run-id", "lab"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
        let output = runner.wait_with_output().unwrap();
        drop(node);
        common::read_report(&dir.join(report), &output)
    };
    let joined = run("intent-node", "joined");
    let scenario_report = &joined["scenarios"][0];
    let reasons = scenario_report["reasons"].to_string();
    assert!(
        !reasons.contains("node:"),
        "a node failed through the router: {reasons}"
    );
    assert!(
        scenario_report["people"][0]["tracks"]
            .as_array()
            .is_some_and(|t| !t.is_empty()),
        "{joined}"
    );
    let refused = run("stranger", "refused");
    let reason = refused["scenarios"][0]["reasons"][0].as_str().unwrap_or("");
    assert!(
        reason.contains("intent node: not ready"),
        "a node of another run joined: {refused}"
    );
}
