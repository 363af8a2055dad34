//! imsim's integration tests: one binary (ripgrep's layout), one module per concern.

mod bad_inputs;
mod cli;
mod common;
mod determinism;
mod experiment;
mod golden;
mod logs;
mod reliability;
mod resume;
mod schedule;
