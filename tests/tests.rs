//! imsim's integration tests: one binary (ripgrep's layout), one module per concern.

mod architecture;
mod bad_inputs;
mod cli;
mod common;
mod determinism;
mod evaluations_table;
mod experiment;
mod golden;
mod issue_23_reliability;
mod live;
mod log_bytes;
mod logs;
mod reliability;
mod resume;
mod schedule;
mod shard_rerun;
mod shards;
mod viewer_logs;
