//! A Zenoh router for nodes on other hosts (`hri-bench router`, or `zenohd -c` with the
//! configuration [`RouterConfig::zenoh_json`] prints): router mode, TLS with certificates the
//! user provides and mutual authentication (a peer without a certificate the CA signed cannot
//! connect), and access control that lets each certificate's common name touch only the keys
//! of the runs it is given (`hri/<run>/**`): any other put, subscription or query is dropped.
//! Scouting stays off.

use std::path::PathBuf;

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::wire::bus::is_loopback;

/// Every message kind Zenoh's access control knows: a peer may do all of them on its run's
/// keys and none elsewhere.
const MESSAGES: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
];

/// One peer the router admits: the common name of its certificate and the run it may use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Admission {
    /// The certificate's subject common name.
    pub common_name: String,
    /// The run id whose keys it may touch.
    pub run: String,
}

impl Admission {
    /// Parses `COMMON_NAME=RUN_ID`.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = || {
            Error::invalid(
                "--allow",
                format!("{text:?}: expected COMMON_NAME=RUN_ID, e.g. intent-node=lab-run"),
            )
        };
        let (common_name, run) = text.split_once('=').ok_or_else(bad)?;
        let valid = |s: &str| {
            !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        };
        if !valid(common_name) || !valid(run) {
            return Err(bad());
        }
        Ok(Self {
            common_name: common_name.to_owned(),
            run: run.to_owned(),
        })
    }
}

/// What the router needs: where it listens, its certificates, whom it admits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RouterConfig {
    /// TLS endpoints, e.g. `tls/127.0.0.1:7448` (loopback unless the user names a host).
    pub listen: Vec<String>,
    /// The certificate authority that signed every peer's and the router's certificates.
    pub ca: PathBuf,
    /// The router's certificate (PEM).
    pub certificate: PathBuf,
    /// The router's private key (PEM).
    pub key: PathBuf,
    /// The peers it admits and their runs.
    pub admissions: Vec<Admission>,
}

impl RouterConfig {
    /// Checks the endpoints, the files and the admissions.
    pub fn validate(&self) -> Result<()> {
        if self.listen.is_empty() {
            return Err(Error::invalid(
                "--listen",
                "no endpoint; expected e.g. tls/127.0.0.1:7448",
            ));
        }
        if let Some(endpoint) = self.listen.iter().find(|e| !e.starts_with("tls/")) {
            return Err(Error::invalid(
                "--listen",
                format!("{endpoint}: the router listens on TLS only (tls/HOST:PORT)"),
            ));
        }
        for (what, path) in [
            ("--ca", &self.ca),
            ("--cert", &self.certificate),
            ("--key", &self.key),
        ] {
            if !path.is_file() {
                return Err(Error::invalid(
                    what,
                    format!("{}: no such file (a PEM file)", path.display()),
                ));
            }
        }
        if self.admissions.is_empty() {
            return Err(Error::invalid(
                "--allow",
                "no peer admitted; expected COMMON_NAME=RUN_ID at least once",
            ));
        }
        for endpoint in &self.listen {
            if !is_loopback(endpoint) {
                log::warn!("router endpoint {endpoint} is not loopback: configured explicitly");
            }
        }
        Ok(())
    }

    /// The Zenoh configuration (JSON; `zenohd -c` reads it too).
    #[must_use]
    pub fn zenoh_json(&self) -> Value {
        let path = |p: &PathBuf| p.display().to_string();
        let mut runs: Vec<&str> = self.admissions.iter().map(|a| a.run.as_str()).collect();
        runs.sort_unstable();
        runs.dedup();
        let rules: Vec<Value> = runs
            .iter()
            .map(|run| {
                json!({
                    "id": format!("run-{run}"),
                    "messages": MESSAGES,
                    "flows": ["ingress", "egress"],
                    "permission": "allow",
                    "key_exprs": [format!("hri/{run}/**")],
                })
            })
            .collect();
        let mut names: Vec<&str> = self
            .admissions
            .iter()
            .map(|a| a.common_name.as_str())
            .collect();
        names.sort_unstable();
        names.dedup();
        let subjects: Vec<Value> = names
            .iter()
            .map(|name| json!({"id": format!("cn-{name}"), "cert_common_names": [name]}))
            .collect();
        let policies: Vec<Value> = self
            .admissions
            .iter()
            .map(|a| {
                json!({
                    "rules": [format!("run-{}", a.run)],
                    "subjects": [format!("cn-{}", a.common_name)],
                })
            })
            .collect();
        json!({
            "mode": "router",
            "listen": {"endpoints": self.listen},
            "connect": {"endpoints": []},
            "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
            "transport": {"link": {"tls": {
                "root_ca_certificate": path(&self.ca),
                "listen_certificate": path(&self.certificate),
                "listen_private_key": path(&self.key),
                "enable_mtls": true,
                "close_link_on_expiration": true,
            }}},
            "access_control": {
                "enabled": true,
                "default_permission": "deny",
                "rules": rules,
                "subjects": subjects,
                "policies": policies,
            },
        })
    }

    /// Opens the router's session (TLS needs a build with the `tls` feature).
    pub fn open(&self) -> Result<zenoh::Session> {
        use zenoh::Wait as _;
        self.validate()?;
        let mut config = zenoh::Config::default();
        crate::wire::bus::apply_leaves(
            &mut config,
            std::path::Path::new("router configuration"),
            "",
            &self.zenoh_json(),
        )?;
        zenoh::open(config)
            .wait()
            .map_err(|e| Error::bus("opening the router", e))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn admissions_parse_and_bad_ones_say_what_is_expected() {
        assert_eq!(
            Admission::parse("intent-node=lab-run").unwrap(),
            Admission {
                common_name: "intent-node".into(),
                run: "lab-run".into()
            }
        );
        for bad in ["intent-node", "=run", "a=", "a=b/c", "a b=c", "a=**"] {
            let error = Admission::parse(bad).unwrap_err().to_string();
            assert!(error.contains("COMMON_NAME=RUN_ID"), "{bad}: {error}");
        }
    }

    /// Each name may use its own runs' keys only, and nothing is allowed by default.
    #[test]
    fn the_access_control_gives_each_name_its_runs_keys() {
        let config = RouterConfig {
            listen: vec!["tls/127.0.0.1:7448".into()],
            ca: "ca.pem".into(),
            certificate: "router.pem".into(),
            key: "router.key".into(),
            admissions: vec![
                Admission::parse("runner=a").unwrap(),
                Admission::parse("node=a").unwrap(),
                Admission::parse("other=b").unwrap(),
            ],
        };
        let json = config.zenoh_json();
        let acl = &json["access_control"];
        assert_eq!(acl["default_permission"], "deny");
        assert_eq!(acl["rules"][0]["key_exprs"], json!(["hri/a/**"]));
        assert_eq!(acl["rules"][1]["key_exprs"], json!(["hri/b/**"]));
        assert_eq!(acl["policies"][2]["subjects"], json!(["cn-other"]));
        assert_eq!(acl["policies"][2]["rules"], json!(["run-b"]));
        assert_eq!(json["transport"]["link"]["tls"]["enable_mtls"], true);
        assert_eq!(json["scouting"]["multicast"]["enabled"], false);
        let error = RouterConfig {
            listen: vec!["tcp/127.0.0.1:7447".into()],
            ..config
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(error.contains("TLS only"), "{error}");
    }
}
