//! The worker pool: the runner's groups run on this many threads, and a
//! batch of several chunks steps them side by side on it. It is
//! process-wide (bevy's `ComputeTaskPool`) and set once; results never
//! depend on its size.

use bevy_tasks::{ComputeTaskPool, TaskPoolBuilder};

/// The stack of every thread that steps a chunk (the runner's workers and
/// the pool's): 64 MiB of address space, of which only the pages touched
/// are ever resident. An optimised build's burst needs far less; a
/// dev-profile build (`cargo run`, opt-level 0) keeps every temporary of
/// the unrolled lane kernel in its frame and overflowed the default 2 MiB.
pub const STACK_BYTES: usize = 64 << 20;

/// Initialises the pool with `threads` workers (default: all cores) and
/// returns the size in use (an earlier initialisation wins).
pub fn init(threads: Option<u32>) -> usize {
    let n =
        threads.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |t| t as usize);
    ComputeTaskPool::get_or_init(|| TaskPoolBuilder::new().num_threads(n).stack_size(STACK_BYTES).build())
        .thread_num()
}

/// Spawns `f` in `scope` on a thread with a [`STACK_BYTES`] stack.
pub fn spawn_scoped<'scope, 'env, T: Send + 'scope>(
    scope: &'scope std::thread::Scope<'scope, 'env>,
    f: impl FnOnce() -> T + Send + 'scope,
) -> std::thread::ScopedJoinHandle<'scope, T> {
    std::thread::Builder::new()
        .stack_size(STACK_BYTES)
        .spawn_scoped(scope, f)
        .unwrap_or_else(|e| panic!("cannot start a worker thread: {e}"))
}
