//! What travels between the nodes and what is kept of it: every topic and message, the
//! loopback Zenoh session, the TLS router for other hosts, the MCAP traces, the live view, and
//! the digest that compares them.

pub mod bus;
pub mod digest;
pub mod live;
pub mod ros2;
pub mod router;
pub mod topics;
pub mod trace;
