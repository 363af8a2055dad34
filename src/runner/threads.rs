//! The worker pool: the runner's groups run on this many threads, and a
//! batch of several chunks steps them side by side on it. It is
//! process-wide (bevy's `ComputeTaskPool`) and set once; results never
//! depend on its size.

use bevy_tasks::{ComputeTaskPool, TaskPoolBuilder};

/// Initialises the pool with `threads` workers (default: all cores) and
/// returns the size in use (an earlier initialisation wins).
pub fn init(threads: Option<u32>) -> usize {
    let n =
        threads.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |t| t as usize);
    ComputeTaskPool::get_or_init(|| TaskPoolBuilder::new().num_threads(n).build()).thread_num()
}
