//! Hostile input and faulty outputs: every case gives a clear error or the right behaviour,
//! never a panic, an abort, a hang or a silent success.

mod common;

use std::io::Read as _;
use std::process::{Command, Stdio};

use common::{assert_failed, fail, shell, succeed};

/// A panic exits with 101 and an abort with a signal; a clean error exits with 1.
fn assert_clean_error(out: &std::process::Output) {
    assert_eq!(
        out.status.code(),
        Some(1),
        "expected a clean error (exit 1): {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_full_disk_or_a_closed_output_is_an_error() {
    if !std::path::Path::new("/dev/full").exists() {
        return;
    }
    let out = shell(r#""$XTASK" adapt --model dmp --letter A --json > /dev/full"#);
    assert_clean_error(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("standard output") && err.contains("space"),
        "{err}"
    );

    let out = shell(r#""$XTASK" adapt --model dmp --letter A --json >&-"#);
    assert_clean_error(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("standard output is closed"), "{err}");

    // discarding the output on purpose is fine
    let out = shell(r#""$XTASK" adapt --model dmp --letter A --json > /dev/null"#);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_reader_that_goes_away_ends_the_run_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["adapt", "--model", "kmp", "--letter", "G", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // close the read end before the adaptation is done, as `… | head -0` would
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "a broken pipe prints nothing: {err}");
}

#[test]
fn a_special_file_is_written_directly_and_a_directory_refused() {
    let dir = tempfile::tempdir().unwrap();
    let null = std::path::Path::new("/dev/null");
    if null.exists() {
        succeed(&[
            "adapt",
            "--model",
            "dmp",
            "--letter",
            "A",
            "--out",
            "/dev/null",
        ]);
        assert!(!std::fs::metadata(null).unwrap().is_file());
    }

    let figure = dir.path().join("figure.png");
    std::fs::create_dir(&figure).unwrap();
    let err = fail(&[
        "adapt",
        "--model",
        "dmp",
        "--letter",
        "A",
        "--plot",
        figure.to_str().unwrap(),
    ]);
    assert!(
        err.contains("figure.png") && err.contains("is a directory"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "nothing but the directory stays: {left:?}");
}

#[test]
fn outputs_that_cannot_be_written_fail_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("a-file");
    std::fs::write(&blocker, b"").unwrap();
    let below = blocker.join("weights.safetensors");
    // the check's own message: the refusal came before training, not from the final write
    let err = fail(&["train", "letters", "--out", below.to_str().unwrap()]);
    assert!(
        err.contains("--out") && err.contains("cannot be written"),
        "{err}"
    );

    let report = dir.path().join("report");
    std::fs::create_dir(&report).unwrap();
    let out = common::xtask(&["regress", "--quick", "--json", report.to_str().unwrap()]);
    let err = assert_failed(out);
    assert!(
        err.contains("--json") && err.contains("is a directory"),
        "{err}"
    );

    let err = fail(&["sim", "peg", "--plot", blocker.to_str().unwrap()]);
    assert!(
        err.contains("--plot") && err.contains("not a directory"),
        "{err}"
    );
}
