//! imsim's integration tests: one binary (ripgrep's layout), one module per
//! subject. A new test goes into the module of what it guards, named for the
//! behaviour it checks; the issue that asked for it goes in that module's
//! `//!` header (or the test's doc comment), not in a file name. Helpers
//! shared by several modules live in `common/`; data in `bad-inputs/`.
//! Unit tests stay inline in `src/` and `systems/`, next to their code.

// Helpers: the command under test, scratch directories, small runs.
mod common;

// The code itself: the layer order of `src/`, no import circle, the
// README's map (`architecture`); no file over 600 lines, `unsafe` only
// where allowed, stderr written by `console/` alone (`source_rules`).
mod architecture;
mod source_rules;

// The documents' tables and numbers that copy the code (docs/tables.md's
// columns, docs/logs.md's channels, docs/model.md's defaults, the constants
// the prose names), read and held to it.
mod docs;

// The model's bits: a replication depends on its seed and parameters
// alone (threads, batches, grouping); the pinned digests; the schedule's
// one declared order.
mod determinism;
mod golden;
mod schedule;

// The command line: parsing, exit codes, its messages; every broken
// config and experiment file of `bad-inputs/`, a bad `IMSIM_ISA` and huge
// values refused in one line (`bad_inputs`); the nearest option to a
// mistyped one (`command_line`).
mod bad_inputs;
mod cli;
mod command_line;

// Jobs: `imsim experiment` and `imsim plot`; checkpoint and resume (any
// stop, any signal, a full disk); shards and `imsim merge`, and a shard
// run again.
mod experiment;
mod resume;
mod shard_rerun;
mod shards;

// What a job writes: the MCAP logs (schemas, read-back, `inspect`), their
// bytes whatever made them, what a viewer needs of them; the evaluations
// table; the live view, which changes no file, and its server.
mod evaluations_table;
mod live;
mod live_server;
mod log_bytes;
mod logs;
mod viewer_logs;

// Hostile conditions, one module per thing guarded: what a command may
// do to an output directory (one process at a time, finished results
// never overwritten without `--force`, names that stay inside:
// `output_directory`); damaged, tampered or foreign files, refused in one
// line (`damaged_files`); what may write near a job's files (`job_files`);
// closed, full and piped standard streams (`standard_streams`); two or
// three signals at once (`signals`). A new hostile case goes with what it
// guards; a full disk and kill -9 are in `resume`.
mod damaged_files;
mod job_files;
mod output_directory;
mod signals;
mod standard_streams;
