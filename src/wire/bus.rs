//! The Zenoh session configuration every part of the bench uses: loopback only, multicast and
//! gossip scouting off, unless the user configures endpoints explicitly.
//!
//! A user's Zenoh configuration file (`--bus-config FILE`, JSON5 in Zenoh's own layout: TLS
//! certificates, a router to connect to, client mode) is laid over these defaults value by
//! value: what the file does not set stays the bench's (scouting off, no listener), not
//! Zenoh's (multicast scouting on, listening on every interface).

use std::path::{Path, PathBuf};

use zenoh::Wait;

use crate::error::{Error, Result};

/// How a session joins the bus.
#[derive(Debug, Clone, Default)]
pub struct BusConfig {
    /// Endpoints to listen on (default: none, an in-process session).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// A Zenoh JSON5 configuration laid over the bench's defaults (see the module's doc).
    pub file: Option<PathBuf>,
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
        if let Some(file) = &self.file {
            apply_file(&mut config, file)?;
        }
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

/// Lays the JSON5 configuration in `file` over `config`, one leaf value at a time (an object
/// the file names replaces none of its siblings' defaults).
pub fn apply_file(config: &mut zenoh::Config, file: &Path) -> Result<()> {
    let bytes = crate::error::read(file)?;
    let text =
        String::from_utf8(bytes).map_err(|e| Error::bad_file(file, format!("not UTF-8: {e}")))?;
    let value: serde_json::Value =
        json5::from_str(&text).map_err(|e| Error::bad_file(file, format!("not JSON5: {e}")))?;
    if !value.is_object() {
        return Err(Error::bad_file(
            file,
            "expected a JSON5 object in Zenoh's configuration layout",
        ));
    }
    apply_leaves(config, file, "", &value)
}

/// Inserts every leaf of `value` (a scalar, an array, or an empty object) at its path.
pub fn apply_leaves(
    config: &mut zenoh::Config,
    file: &Path,
    path: &str,
    value: &serde_json::Value,
) -> Result<()> {
    match value {
        serde_json::Value::Object(fields) if !fields.is_empty() => {
            for (key, inner) in fields {
                let child = if path.is_empty() {
                    key.clone()
                } else {
                    format!("{path}/{key}")
                };
                apply_leaves(config, file, &child, inner)?;
            }
            Ok(())
        }
        leaf => config
            .insert_json5(path, &leaf.to_string())
            .map_err(|e| Error::bad_file(file, format!("field {path} = {leaf}: {e}"))),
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

    /// A file that sets one scouting value keeps the others off; a bad field is named.
    #[test]
    fn a_users_file_is_laid_over_the_defaults_value_by_value() {
        let dir = std::env::temp_dir().join(format!("bus-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_default();
        let file = dir.join("zenoh.json5");
        std::fs::write(
            &file,
            "{ mode: 'client', connect: { endpoints: ['tcp/127.0.0.1:7448'] }, scouting: { timeout: 1234 } }",
        )
        .unwrap_or_default();
        let config = BusConfig {
            file: Some(file.clone()),
            ..BusConfig::default()
        }
        .zenoh_config()
        .ok();
        let text = config.map(|c| format!("{c}")).unwrap_or_default();
        let value: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        assert_eq!(value["mode"], "client", "{text}");
        assert_eq!(value["scouting"]["timeout"], 1234, "{text}");
        assert_eq!(value["scouting"]["multicast"]["enabled"], false, "{text}");
        assert_eq!(
            value["connect"]["endpoints"],
            serde_json::json!(["tcp/127.0.0.1:7448"])
        );
        std::fs::write(&file, "{ scouting: { multicast: { enabled: 'maybe' } } }")
            .unwrap_or_default();
        let error = BusConfig {
            file: Some(file.clone()),
            ..BusConfig::default()
        }
        .zenoh_config()
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
        assert!(
            error.contains("zenoh.json5") && error.contains("scouting/multicast/enabled"),
            "{error}"
        );
    }
}
