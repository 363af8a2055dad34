//! Interruption by signals (issue 37): two signals at the same instant
//! (Ctrl-C twice, or SIGINT and SIGTERM together) still checkpoint every
//! group before the exit, say so as an interruption (not as an error), and
//! the resumed run writes the files of an uninterrupted one.

use crate::common::{imsim, imsim_command, job_files, scratch, stderr};

use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn issue_37_two_signals_at_once_still_checkpoint_every_group() {
    let dir = scratch("issue-37-two-signals");
    let reference = dir.join("reference");
    let args = |out: &Path| -> Vec<String> {
        let a =
            "run --condition tp --replications 4 --group-size 1 --threads 2 --trials 100000 --force --out";
        let mut a: Vec<String> = a.split(' ').map(String::from).collect();
        a.push(out.to_str().unwrap().into());
        a
    };
    let o = imsim(&args(&reference).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    for (case, signals) in [("int-int", "-INT -INT"), ("term-int", "-TERM -INT")] {
        let out = dir.join(case);
        let child =
            imsim_command().args(args(&out)).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        // Once the first groups are under way (their logs are open).
        let started = std::time::Instant::now();
        while !out.join("logs").exists() {
            assert!(started.elapsed() < Duration::from_secs(60), "{case}: the run never started");
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(300));
        // Both signals from one process, one right after the other.
        let (first, second) = signals.split_once(' ').unwrap();
        let pid = child.id().to_string();
        let script = format!("kill {first} {pid}; kill {second} {pid}");
        assert!(std::process::Command::new("sh").args(["-c", &script]).status().unwrap().success());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        // Two at once may come in either order: the one the run stopped
        // for is named, and gives the exit status.
        let last = err.lines().last().unwrap_or_default();
        let (name, code) = if last.contains("SIGTERM") { ("SIGTERM", 143) } else { ("SIGINT", 130) };
        assert_eq!(o.status.code(), Some(code), "{case}: {err}");
        assert!(
            last.starts_with(&format!("imsim: interrupted by {name}: every group's state is saved")),
            "{case}: {err}"
        );
        assert!(!err.contains("error"), "{case}: an interruption, not an error: {err}");
        // Every group that started is in the checkpoint; the resume goes on
        // from it (not from the start) and ends with the uninterrupted files.
        let manifest = out.join("checkpoint/manifest.json");
        assert!(manifest.exists(), "{case}: {err}");
        let groups = std::fs::read_dir(out.join("checkpoint")).unwrap().count() - 1;
        assert!(groups >= 2, "{case}: {groups} group files");
        let resumed = imsim(&["resume", out.to_str().unwrap()]);
        assert!(resumed.status.success(), "{case}: {}", stderr(&resumed));
        let (want, got) = (job_files(&reference), job_files(&out));
        assert_eq!(got.len(), want.len(), "{case}");
        for ((path, bytes), (_, reference)) in got.iter().zip(&want) {
            assert!(bytes == reference, "{case}: {} differs after the resume", path.display());
        }
    }
}
