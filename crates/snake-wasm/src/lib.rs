//! WebAssembly bindings of snake-rs (placeholder until issue 5 lands).
