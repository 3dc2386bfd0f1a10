//! LCM messages of the walking system.
//!
//! The `.lcm` files in `lcm_types/lcm/` are the one source of truth; the Rust types are
//! generated from them at build time by `lcm_codegen` (see `build.rs`).

mod message;
pub use message::{DecodeError, EncodeError, LcmMessage};
