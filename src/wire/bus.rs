//! The Zenoh session configuration every part of the bench uses: loopback only, multicast and
//! gossip scouting off, unless the user configures endpoints explicitly.

use zenoh::Wait;

use crate::error::{Error, Result};

/// How a session joins the bus.
#[derive(Debug, Clone, Default)]
pub struct BusConfig {
    /// Endpoints to listen on (default: none, an in-process session).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
}

/// Whether an endpoint stays on this machine.
#[must_use]
pub fn is_loopback(endpoint: &str) -> bool {
    endpoint.contains("127.0.0.1") || endpoint.contains("localhost") || endpoint.contains("[::1]")
}

impl BusConfig {
    /// The Zenoh configuration: peer mode, no multicast or gossip scouting, only the given
    /// endpoints (none by default, so nothing listens on any interface).
    pub fn zenoh_config(&self) -> Result<zenoh::Config> {
        let mut config = zenoh::Config::default();
        let set = |config: &mut zenoh::Config, key: &str, value: String| {
            config
                .insert_json5(key, &value)
                .map_err(|e| Error::bus(format!("config {key} = {value}"), e))
        };
        let list = |endpoints: &[String]| {
            serde_json::to_string(endpoints)
                .map_err(|e| Error::invalid("zenoh endpoints", e.to_string()))
        };
        set(&mut config, "mode", "\"peer\"".to_owned())?;
        set(
            &mut config,
            "scouting/multicast/enabled",
            "false".to_owned(),
        )?;
        set(&mut config, "scouting/gossip/enabled", "false".to_owned())?;
        set(&mut config, "listen/endpoints", list(&self.listen)?)?;
        set(&mut config, "connect/endpoints", list(&self.connect)?)?;
        for endpoint in self.listen.iter().chain(&self.connect) {
            if !is_loopback(endpoint) {
                log::warn!("zenoh endpoint {endpoint} is not loopback: configured explicitly");
            }
        }
        Ok(config)
    }

    /// Opens a session.
    pub fn open(&self) -> Result<zenoh::Session> {
        zenoh::open(self.zenoh_config()?)
            .wait()
            .map_err(|e| Error::bus("opening the session", e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_configuration_scouts_nothing_and_listens_nowhere() {
        let config = BusConfig::default().zenoh_config().ok();
        let text = config.map(|c| format!("{c}")).unwrap_or_default();
        let value: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        assert_eq!(value["scouting"]["multicast"]["enabled"], false, "{text}");
        assert_eq!(value["scouting"]["gossip"]["enabled"], false, "{text}");
        assert_eq!(
            value["listen"]["endpoints"],
            serde_json::json!([]),
            "{text}"
        );
        assert_eq!(
            value["connect"]["endpoints"],
            serde_json::json!([]),
            "{text}"
        );
        assert!(is_loopback("tcp/127.0.0.1:7447") && !is_loopback("tcp/0.0.0.0:7447"));
    }
}
