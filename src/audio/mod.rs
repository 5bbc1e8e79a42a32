//! Audio in: decoding files to mono samples, and a streaming level meter.

#[cfg(not(target_arch = "wasm32"))]
pub mod decode;
pub mod level;
