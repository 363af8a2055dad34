//! imsim's integration tests: one binary (ripgrep's layout), one module per concern.

mod architecture;
mod bad_inputs;
mod cli;
mod command_line;
mod common;
mod determinism;
mod evaluations_table;
mod experiment;
mod golden;
mod issue_23_reliability;
mod job_files;
mod live;
mod live_server;
mod log_bytes;
mod logs;
mod reliability;
mod resume;
mod schedule;
mod shard_rerun;
mod shards;
mod signals;
mod viewer_logs;
