//! # snake-io
//!
//! What the simulator writes, kept out of the numerical core
//! (`snake-core`): the trajectory table ([`record`]: column names, column
//! selections, a streaming CSV writer with shortest round-trip numbers)
//! and output files that appear only when complete ([`output`]).
//!
//! This crate has no `unsafe`: the one system call beyond `std`
//! (`renameat2` with `RENAME_EXCHANGE`, see [`output`]) goes through
//! `rustix`.

#![forbid(unsafe_code)]

pub mod output;
pub mod record;
