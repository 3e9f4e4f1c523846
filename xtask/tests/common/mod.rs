//! Running the release-built command line from tests, as a user would.

#![allow(dead_code)]

use std::process::Command;

/// Runs the command line with `args` and collects its output.
pub fn xtask(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .output()
        .expect("run xtask")
}

/// Fails the test, with the command's stderr, unless it succeeded.
pub fn assert_succeeded(out: std::process::Output) -> std::process::Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs xtask and fails the test unless it succeeds.
pub fn succeed(args: &[&str]) -> std::process::Output {
    assert_succeeded(xtask(args))
}

/// The command's stderr; fails the test, with its stdout, if the command succeeded.
pub fn assert_failed(out: std::process::Output) -> String {
    assert!(
        !out.status.success(),
        "expected a failure, got: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Runs xtask, which must fail, and returns its stderr.
pub fn fail(args: &[&str]) -> String {
    assert_failed(xtask(args))
}

/// Runs xtask, which must succeed and print one JSON object.
pub fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&succeed(args).stdout).expect("one JSON object")
}

/// Runs `sh -c SCRIPT` with `$XTASK` naming the command line, for redirections a test cannot
/// set up through `Command` (a closed descriptor, `/dev/full`).
pub fn shell(script: &str) -> std::process::Output {
    Command::new("sh")
        .arg("-c")
        .arg(script)
        .env("XTASK", env!("CARGO_BIN_EXE_xtask"))
        .output()
        .expect("run sh")
}

/// The workspace's root folder.
pub fn workspace() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The text of `scenarios/NAME` with its URDF made absolute, so it loads from any folder.
pub fn scenario_text(name: &str) -> String {
    let text = std::fs::read_to_string(workspace().join("scenarios").join(name)).unwrap();
    let urdf = workspace().join("assets/robots/panda7/panda7.urdf");
    text.replace(
        "urdf = \"../assets/robots/panda7/panda7.urdf\"",
        &format!("urdf = {urdf:?}"),
    )
}
