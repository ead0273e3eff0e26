//! Python bindings of snake-rs (placeholder until issue 4 lands).
