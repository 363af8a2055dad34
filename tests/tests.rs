//! imsim's integration tests: one binary (ripgrep's layout), one module per concern.

mod architecture;
mod bad_inputs;
mod cli;
mod cluster;
mod common;
mod determinism;
mod experiment;
mod golden;
mod issue_13_viewer_logs;
mod issue_23_idempotent_shard;
mod issue_23_log_bytes;
mod issue_23_reliability;
mod issue_24_evaluations;
mod issue_25_live;
mod logs;
mod reliability;
mod resume;
mod schedule;
