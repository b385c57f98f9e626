//! `router`: a Zenoh router for nodes on other hosts, TLS with mutual authentication and access
//! control per run (`hri_bench::wire::router`).

use std::path::PathBuf;

use clap::Args;
use hri_bench::running::runner::stop_flag;
use hri_bench::wire::router::{Admission, RouterConfig};

#[derive(Debug, Args)]
pub struct RouterArgs {
    /// TLS endpoint to listen on (repeatable).
    #[arg(long, default_value = "tls/127.0.0.1:7448")]
    listen: Vec<String>,
    /// The certificate authority (PEM) that signed the router's and every peer's certificate.
    #[arg(long)]
    ca: PathBuf,
    /// The router's certificate (PEM).
    #[arg(long)]
    cert: PathBuf,
    /// The router's private key (PEM).
    #[arg(long)]
    key: PathBuf,
    /// A peer to admit: the common name of its certificate and the run whose keys
    /// (`hri/<run>/**`) it may touch, COMMON_NAME=RUN_ID (repeatable).
    #[arg(long, value_name = "COMMON_NAME=RUN_ID", required = true)]
    allow: Vec<String>,
    /// Print the Zenoh configuration (for `zenohd -c`) and exit.
    #[arg(long)]
    print_config: bool,
}

pub fn run(args: &RouterArgs) -> anyhow::Result<()> {
    let config = RouterConfig {
        listen: args.listen.clone(),
        ca: args.ca.clone(),
        certificate: args.cert.clone(),
        key: args.key.clone(),
        admissions: args
            .allow
            .iter()
            .map(|a| Admission::parse(a))
            .collect::<Result<_, _>>()?,
    };
    if args.print_config {
        config.validate()?;
        println!("{}", serde_json::to_string_pretty(&config.zenoh_json())?);
        return Ok(());
    }
    if !cfg!(feature = "tls") {
        anyhow::bail!(
            "this hri-bench was built without the `tls` feature: rebuild with it (the default), or run `zenohd -c` on the configuration `--print-config` prints"
        );
    }
    let stop = stop_flag();
    let session = config.open()?;
    eprintln!(
        "router {} listening on {} (mutual TLS; {} admitted); Ctrl-C to stop",
        session.zid(),
        config.listen.join(", "),
        config
            .admissions
            .iter()
            .map(|a| format!("{} on run {}", a.common_name, a.run))
            .collect::<Vec<_>>()
            .join(", ")
    );
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    drop(session);
    Ok(())
}
