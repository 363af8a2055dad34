//! The command under test: `imsim(&["run", …])` builds a run of the
//! binary, and its verb says what the test expects of it: `.ok()` (exit 0),
//! `.stdout()` (exit 0, what it printed), `.refused(code, text)` (a
//! one-line error), `.interrupted(code)` (stopped by a signal, with its
//! checkpoint) or `.exits(code)`; `.output()` when the test looks itself.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

/// A command that runs the `imsim` binary; through the runner prefix in
/// `IMSIM_TEST_RUNNER` when set (e.g. `qemu-aarch64 -L /usr/aarch64-linux-gnu`
/// for a cross-built binary, where binfmt_misc is not mounted).
fn imsim_command() -> Command {
    let bin = env!("CARGO_BIN_EXE_imsim");
    let runner = std::env::var("IMSIM_TEST_RUNNER").unwrap_or_default();
    let mut words = runner.split_whitespace();
    match words.next() {
        Some(program) => {
            let mut c = Command::new(program);
            c.args(words).arg(bin);
            c
        }
        None => Command::new(bin),
    }
}

/// The `imsim` binary with `args`, to be run by one of [`Imsim`]'s verbs.
pub fn imsim<I: IntoIterator<Item = S>, S: AsRef<OsStr>>(args: I) -> Imsim {
    Imsim { command: imsim_command(), shown: Vec::new() }.args(args)
}

/// One run of the binary, being built ([`imsim`]).
pub struct Imsim {
    /// The command.
    command: Command,
    /// Its arguments, for the messages of a failed assertion.
    shown: Vec<String>,
}

impl Imsim {
    /// Adds `args`.
    pub fn args<I: IntoIterator<Item = S>, S: AsRef<OsStr>>(mut self, args: I) -> Self {
        for a in args {
            self.shown.push(a.as_ref().to_string_lossy().into_owned());
            self.command.arg(a);
        }
        self
    }

    /// Sets the environment variable `key` to `value`.
    pub fn env(mut self, key: &str, value: &str) -> Self {
        self.command.env(key, value);
        self
    }

    /// Runs it in `dir`.
    pub fn current_dir(mut self, dir: &Path) -> Self {
        self.command.current_dir(dir);
        self
    }

    /// Gives it `stdin`.
    pub fn stdin(mut self, stdin: impl Into<Stdio>) -> Self {
        self.command.stdin(stdin);
        self
    }

    /// Sends its stdout to `stdout` (a file, `/dev/full`).
    pub fn stdout_to(mut self, stdout: impl Into<Stdio>) -> Self {
        self.command.stdout(stdout);
        self
    }

    /// Starts it with `stdout`, its stderr piped.
    pub fn spawn(self, stdout: Stdio) -> Child {
        let shown = self.shown.clone();
        let mut command = self.command;
        command
            .stdout(stdout)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn imsim {shown:?}: {e}"))
    }

    /// The command itself, to spawn it (a test that signals it or reads
    /// its output as it comes).
    pub fn command(self) -> Command {
        self.command
    }

    /// Runs it to its end, whatever its exit.
    pub fn output(mut self) -> Output {
        self.command.output().unwrap_or_else(|e| panic!("spawn imsim {:?}: {e}", self.shown))
    }

    /// Runs it and asserts that it exits with `code`; its output.
    pub fn exits(self, code: i32) -> Output {
        let shown = self.shown.clone();
        let out = self.output();
        assert_eq!(out.status.code(), Some(code), "imsim {shown:?}: {}", stderr(&out));
        out
    }

    /// Runs it and asserts that it succeeds (exit 0); its output.
    pub fn ok(self) -> Output {
        self.exits(0)
    }

    /// Runs it, asserts that it succeeds, and returns what it printed.
    pub fn stdout(self) -> String {
        String::from_utf8_lossy(&self.ok().stdout).into_owned()
    }

    /// Runs it and asserts that it is refused ([`assert_refused`]); the
    /// line it said.
    pub fn refused(self, code: i32, text: &str) -> String {
        let shown = self.shown.clone();
        assert_refused(&self.exits(code), code, text, &format!("imsim {shown:?}"))
    }

    /// Runs it and asserts that it was stopped by a signal
    /// ([`assert_interrupted`]); its output.
    pub fn interrupted(self, code: i32) -> Output {
        let shown = self.shown.clone();
        let out = self.exits(code);
        assert_interrupted(&out, code, &format!("imsim {shown:?}"));
        out
    }
}

/// Asserts that the ended imsim `out` was refused: exit `code`, and on
/// stderr one line, imsim's error, that holds `text`, and no panic;
/// `context` starts every message. Returns that line.
pub fn assert_refused(out: &Output, code: i32, text: &str, context: &str) -> String {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(code), "{context}: {err}");
    assert!(err.starts_with("imsim: error: "), "{context}: imsim's error: {err}");
    assert!(err.contains(text), "{context}: expected {text:?} in {err}");
    assert_eq!(err.lines().count(), 1, "{context}: one line: {err}");
    assert!(!err.contains("panicked"), "{context}: {err}");
    err
}

/// Asserts that the ended imsim `out` was stopped by a signal: exit `code`
/// (130 for SIGINT or the `--halt-after` stop, 143 for SIGTERM), saying in
/// one line how to resume, and no panic; `context` starts every message.
pub fn assert_interrupted(out: &Output, code: i32, context: &str) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(code), "{context}: {err}");
    assert!(err.contains("imsim resume") && !err.contains("panicked"), "{context}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{context}: one line: {err}");
}

/// `imsim merge` of `parts` into `out`.
pub fn merge(parts: &[PathBuf], out: &Path) -> Imsim {
    imsim(["merge"]).args(parts).args(["--out", out.to_str().unwrap()])
}

/// Sends the signal `name` (`INT`, `TERM`, `KILL`, `STOP`, `CONT`) to
/// `pid`, with the shell's builtin kill (no procps on a minimal machine).
pub fn send_signal(pid: u32, name: &str) {
    let sent = Command::new("sh").args(["-c", &format!("kill -{name} {pid}")]).status().unwrap();
    assert!(sent.success(), "kill -{name} {pid}");
}

/// The binary's stderr, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
