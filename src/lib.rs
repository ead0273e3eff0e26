//! Workspace root of snake-rs: it re-exports [`snake_core`] so that the
//! top-level `tests/` and `benches/` can use the simulator. The product
//! lives in `crates/`.
pub use snake_core::*;
