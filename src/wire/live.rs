//! A live view of a run: a Foxglove WebSocket server (the `foxglove` crate, on loopback unless
//! told otherwise) that streams the channels a trace records — the camera image, boxes and
//! keypoints, probabilities, the arm, the case on view — as the run goes. The trace writer
//! ([`crate::wire::trace::Trace`]) feeds it every message it derives, with the same schemas.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use crate::error::{Error, Result};

/// Where the live view listens unless told otherwise: loopback, Foxglove's usual port.
pub const DEFAULT_LIVE_ADDRESS: &str = "127.0.0.1:8765";

/// A running Foxglove WebSocket server and its channels, one per topic.
pub struct LiveView {
    context: Arc<Context>,
    server: Option<foxglove::WebSocketServerHandle>,
    channels: Mutex<BTreeMap<String, Arc<RawChannel>>>,
    port: u16,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView")
            .field("port", &self.port)
            .finish()
    }
}

impl LiveView {
    /// Starts the server on `address` (`HOST:PORT`; port 0 picks a free one).
    pub fn start(address: &str) -> Result<Self> {
        let bad = |reason: String| Error::invalid(format!("--live {address}"), reason);
        let (host, port) = address
            .rsplit_once(':')
            .ok_or_else(|| bad("expected HOST:PORT, e.g. 127.0.0.1:8765".to_owned()))?;
        let port: u16 = port
            .parse()
            .map_err(|_| bad(format!("{port:?} is not a port number")))?;
        let context = Context::new();
        let server = WebSocketServer::new()
            .name("hri-bench")
            .bind(host, port)
            .context(&context)
            .start_blocking()
            .map_err(|e| bad(format!("cannot start the Foxglove WebSocket server: {e}")))?;
        let port = server.port();
        Ok(Self {
            context,
            server: Some(server),
            channels: Mutex::new(BTreeMap::new()),
            port,
        })
    }

    /// The port it listens on.
    #[must_use]
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Streams one JSON message on `topic` (its channel made on first use with `schema_name`
    /// and `schema_text`, a JSON Schema) at `time_ns`.
    pub fn log(
        &self,
        topic: &str,
        schema_name: &str,
        schema_text: &str,
        time_ns: u64,
        data: &[u8],
    ) {
        let Ok(mut channels) = self.channels.lock() else {
            return;
        };
        let channel = match channels.get(topic) {
            Some(channel) => channel.clone(),
            None => {
                let built = ChannelBuilder::new(topic)
                    .context(&self.context)
                    .message_encoding("json")
                    .schema(Schema::new(
                        schema_name,
                        "jsonschema",
                        schema_text.as_bytes().to_vec(),
                    ))
                    .build_raw();
                match built {
                    Ok(channel) => {
                        channels.insert(topic.to_owned(), channel.clone());
                        channel
                    }
                    Err(e) => {
                        log::warn!("live view: cannot open channel {topic}: {e}");
                        return;
                    }
                }
            }
        };
        drop(channels);
        channel.log_with_meta(data, PartialMetadata::with_log_time(time_ns));
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        if let Some(server) = self.server.take() {
            // Stops accepting and closes the clients; the run is over.
            drop(server.stop());
        }
    }
}
