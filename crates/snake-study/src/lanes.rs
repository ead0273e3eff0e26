//! The batched lanes' CPU dispatch: the core's lane loop
//! ([`snake_core::batch::run_lanes`], generic over the lane count and
//! inlined into its caller) compiled here once for AVX2 and once for
//! AVX-512F, and the widest one the CPU has chosen at run time
//! ([`lane_width`]).
//!
//! Why here: `#[target_feature]` functions are `unsafe` to call, and the
//! numerical core is `#![forbid(unsafe_code)]`; the two calls below are
//! this workspace's only `unsafe` for speed, each right after the run-time
//! check that makes it sound. (The `multiversion` crate would write the
//! same shim by macro, but as a dependency of the core it would break the
//! core's "nalgebra and thiserror only" rule.) `cargo bench --bench batch
//! -- 64 3` measures that the lanes are as fast as when the shim lived in
//! the core (docs/performance.md, "Batched lanes").

use std::sync::atomic::AtomicBool;

pub use snake_core::batch::{lane_width, MAX_LANES};
use snake_core::batch::{run_lanes, BatchCase, BatchStats, LaneResult};

/// Runs every case that `next` hands out (`(id, case)`, `None` once the
/// queue is empty) in lock-step lanes of the CPU's [`lane_width`], and
/// hands each result to `done` with its id as soon as its lane finishes
/// (in the order the cases end). `max_dim` is the largest
/// [`BatchCase::dimension`] `next` may hand out (smaller systems are padded
/// with exact zeros); a larger case is reported as an error. A set
/// `cancel` ends every running case with
/// [`RunError::Cancelled`](snake_core::RunError::Cancelled) and starts no
/// more.
pub fn run_batch(
    max_dim: usize,
    next: &mut dyn FnMut() -> Option<(usize, BatchCase)>,
    done: &mut dyn FnMut(usize, LaneResult),
    cancel: Option<&AtomicBool>,
) -> BatchStats {
    run_batch_with_width(lane_width(), max_dim, next, done, cancel)
}

/// [`run_batch`] with `width` lanes (1 to [`MAX_LANES`]; rounded up to 1,
/// 2, 4 or 8). The results do not depend on the width (bit for bit), only
/// the speed does; the width a CPU cannot run natively is still correct
/// (the compiler splits the vectors).
pub fn run_batch_with_width(
    width: usize,
    max_dim: usize,
    next: &mut dyn FnMut() -> Option<(usize, BatchCase)>,
    done: &mut dyn FnMut(usize, LaneResult),
    cancel: Option<&AtomicBool>,
) -> BatchStats {
    match width {
        0 | 1 => run_lanes::<1>(max_dim, next, done, cancel),
        2 => run_lanes::<2>(max_dim, next, done, cancel),
        3 | 4 => {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { run_avx2(max_dim, next, done, cancel) };
            }
            run_lanes::<4>(max_dim, next, done, cancel)
        }
        _ => {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above).
                return unsafe { run_avx512(max_dim, next, done, cancel) };
            }
            run_lanes::<8>(max_dim, next, done, cancel)
        }
    }
}

/// Four lanes compiled for AVX2 (one 256-bit register per component).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2(
    max_dim: usize,
    next: &mut dyn FnMut() -> Option<(usize, BatchCase)>,
    done: &mut dyn FnMut(usize, LaneResult),
    cancel: Option<&AtomicBool>,
) -> BatchStats {
    run_lanes::<4>(max_dim, next, done, cancel)
}

/// Eight lanes compiled for AVX-512F (one 512-bit register per component).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn run_avx512(
    max_dim: usize,
    next: &mut dyn FnMut() -> Option<(usize, BatchCase)>,
    done: &mut dyn FnMut(usize, LaneResult),
    cancel: Option<&AtomicBool>,
) -> BatchStats {
    run_lanes::<8>(max_dim, next, done, cancel)
}
