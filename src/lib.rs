//! Workspace root of snake-rs. This package exists so that the top-level
//! `tests/` and `benches/` run under `cargo test` and `cargo bench`; they use
//! [`snake_core`] directly. The product lives in `crates/`.
pub use snake_core;
