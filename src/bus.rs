//! The Zenoh session configuration every part of the bench uses: loopback only, multicast and
//! gossip scouting off, unless the user configures endpoints explicitly.

use anyhow::Context;
use zenoh::Wait;

/// How a session joins the bus.
#[derive(Debug, Clone, Default)]
pub struct BusConfig {
    /// Endpoints to listen on (default: none, an in-process session).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
}

impl BusConfig {
    /// The Zenoh configuration: peer mode, no multicast or gossip scouting, only the given
    /// endpoints (none by default, so nothing listens on any interface).
    pub fn zenoh_config(&self) -> anyhow::Result<zenoh::Config> {
        let mut config = zenoh::Config::default();
        let set = |config: &mut zenoh::Config, key: &str, value: String| {
            config
                .insert_json5(key, &value)
                .map_err(|e| anyhow::anyhow!("zenoh config {key} = {value}: {e}"))
        };
        set(&mut config, "mode", "\"peer\"".to_owned())?;
        set(
            &mut config,
            "scouting/multicast/enabled",
            "false".to_owned(),
        )?;
        set(&mut config, "scouting/gossip/enabled", "false".to_owned())?;
        set(
            &mut config,
            "listen/endpoints",
            serde_json::to_string(&self.listen)?,
        )?;
        set(
            &mut config,
            "connect/endpoints",
            serde_json::to_string(&self.connect)?,
        )?;
        for endpoint in self.listen.iter().chain(&self.connect) {
            if !endpoint.contains("127.0.0.1")
                && !endpoint.contains("localhost")
                && !endpoint.contains("[::1]")
            {
                log::warn!("zenoh endpoint {endpoint} is not loopback: configured explicitly");
            }
        }
        Ok(config)
    }

    /// Opens a session.
    pub fn open(&self) -> anyhow::Result<zenoh::Session> {
        zenoh::open(self.zenoh_config()?)
            .wait()
            .map_err(|e| anyhow::anyhow!("{e}"))
            .context("opening the zenoh session")
    }
}
