//! Hostile input and faulty outputs: every case gives a clear error or the right behaviour,
//! never a panic, an abort, a hang or a silent success.

mod common;

use std::io::Read as _;
use std::process::{Command, Stdio};

use common::{assert_failed, fail, shell, succeed, workspace};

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

/// `scenarios/NAME` with `from` replaced by `to` (which must be there) and the URDF made
/// absolute, written into `dir`.
fn scenario_variant(dir: &std::path::Path, name: &str, from: &str, to: &str) -> String {
    let text = common::scenario_text(name);
    assert!(text.contains(from), "{name} no longer has `{from}`");
    let text = text.replace(from, to);
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn demonstration_files_with_traps_give_clear_errors_or_load() {
    let dir = tempfile::tempdir().unwrap();
    // a spreadsheet's byte-order mark is not part of the header
    let bom = dir.path().join("bom.csv");
    let mut text = String::from("\u{feff}t,x,y\n");
    for i in 0..50 {
        let t = i as f64 * 0.02;
        text.push_str(&format!("{t},{},{}\n", t.sin(), t * t));
    }
    std::fs::write(&bom, text).unwrap();
    succeed(&["adapt", "--demos", bom.to_str().unwrap(), "--json"]);

    // MATLAB v7.3 is HDF5: say how to save a readable file
    let path = workspace().join("tests/fuzz-corpus/mat-v73-hdf5.mat");
    let err = fail(&["adapt", "--demos", path.to_str().unwrap()]);
    assert!(err.contains("v7.3") && err.contains("-v7"), "{err}");

    // a recording longer than the GP can factor: refused with the size, then resampled
    let long = dir.path().join("long.csv");
    let mut text = String::from("t,x,y\n");
    for i in 0..20_000 {
        let t = i as f64 * 1e-3;
        text.push_str(&format!("{t},{},{}\n", t.sin(), t.cos()));
    }
    std::fs::write(&long, text).unwrap();
    let err = fail(&["adapt", "--demos", long.to_str().unwrap()]);
    assert!(
        err.contains("20000") && err.contains("5000") && err.contains("--resample"),
        "{err}"
    );
    let out = common::json(&[
        "adapt",
        "--demos",
        long.to_str().unwrap(),
        "--resample",
        "300",
        "--json",
    ]);
    assert_eq!(out["n_points"], 300);
    assert!(fail(&["adapt", "--resample", "2"]).contains("--resample"));
}

#[test]
fn values_that_overflow_or_make_no_sense_are_refused() {
    let err = fail(&["adapt", "--start", "1e300,1e300", "--json"]);
    assert!(err.contains("start") && err.contains("beyond"), "{err}");
    let err = fail(&["tune", "--optimizer", "gd", "--learning-rate=-5"]);
    assert!(err.contains("learning rate"), "{err}");
    let err = fail(&["tune", "--optimizer", "gd", "--learning-rate", "NaN"]);
    assert!(
        err.contains("learning rate") && !err.contains("k_h"),
        "{err}"
    );
    for optimizer in ["gd", "bo"] {
        let err = fail(&["tune", "--optimizer", optimizer, "--iters", "1000000000000"]);
        assert!(err.contains("at most"), "{err}");
    }
    let err = fail(&["sim", "peg", "--iters", "18446744073709551615"]);
    assert!(err.contains("at most"), "{err}");
}

#[test]
fn scenario_fields_beyond_their_budget_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let peg = scenario_variant(dir.path(), "peg.toml", "duration = 4.0", "duration = 1e300");
    let err = fail(&["sim", "peg", "--scenario", &peg]);
    assert!(
        err.contains("peg.toml") && err.contains("duration"),
        "{err}"
    );

    let push = scenario_variant(dir.path(), "push.toml", "count = 5", "count = 100000");
    let err = fail(&["sim", "push", "--scenario", &push]);
    assert!(
        err.contains("push.toml") && err.contains("count") && err.contains("at most"),
        "{err}"
    );

    // a block inside the robot's base, and a demonstration out of reach: refused, not run
    let base = scenario_variant(
        dir.path(),
        "push.toml",
        "centre = [0.45, 0.0]",
        "centre = [0.02, 0.0]",
    );
    let err = fail(&["sim", "push", "--scenario", &base]);
    assert!(
        err.contains("block.centre") && err.contains("base"),
        "{err}"
    );
    let far = scenario_variant(
        dir.path(),
        "peg.toml",
        "start = [0.35, -0.25, 0.30]",
        "start = [1.5, -0.25, 0.30]",
    );
    let err = fail(&["sim", "peg", "--scenario", &far]);
    assert!(err.contains("demo.start") && err.contains("reach"), "{err}");

    let friction = scenario_variant(dir.path(), "peg.toml", "friction = 0.4", "friction = nan");
    let err = fail(&["sim", "peg", "--scenario", &friction]);
    assert!(err.contains("friction"), "{err}");

    let perturbed = scenario_variant(
        dir.path(),
        "peg.toml",
        "[task]",
        "[perturbation]\nlink_mass_scale = -1.0\n\n[task]",
    );
    let err = fail(&["sim", "peg", "--scenario", &perturbed]);
    assert!(err.contains("link_mass_scale"), "{err}");
}

#[test]
fn weights_whose_metadata_declares_a_huge_network_are_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let models = workspace().join("assets/models");
    let weights = dir.path().join("w.safetensors");
    std::fs::copy(models.join("letters.safetensors"), &weights).unwrap();
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(models.join("letters.safetensors.json")).unwrap(),
    )
    .unwrap();
    for (field, value) in [
        ("hidden", serde_json::json!(1u64 << 40)),
        ("n_points", serde_json::json!(u64::MAX)),
    ] {
        let mut meta = meta.clone();
        meta["config"][field] = value;
        std::fs::write(
            dir.path().join("w.safetensors.json"),
            serde_json::to_string(&meta).unwrap(),
        )
        .unwrap();
        let out = common::xtask(&[
            "tune",
            "--optimizer",
            "gd",
            "--iters",
            "1",
            "--weights",
            weights.to_str().unwrap(),
        ]);
        assert_clean_error(&out);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("w.safetensors") || err.contains("parameters"),
            "{field}: {err}"
        );
    }
    let mut meta = meta.clone();
    meta["members"] = serde_json::json!(1u64 << 40);
    std::fs::write(
        dir.path().join("w.safetensors.json"),
        serde_json::to_string(&meta).unwrap(),
    )
    .unwrap();
    let err = fail(&[
        "tune",
        "--iters",
        "1",
        "--weights",
        weights.to_str().unwrap(),
    ]);
    assert!(err.contains("members"), "{err}");
}

/// Counts that would run for hours (or train on nothing) are refused with their range.
#[test]
fn counts_beyond_their_budget_or_of_nothing_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("w.safetensors");
    let w = weights.to_str().unwrap();
    let report = dir.path().join("e");
    let r = report.to_str().unwrap();
    for (args, flag) in [
        (vec!["regress", "--quick", "--jobs", "0"], "--jobs"),
        (
            vec!["regress", "--quick", "--random-thetas", "100000000"],
            "--random-thetas",
        ),
        (
            vec!["train", "letters", "--triplets", "0", "--out", w],
            "--triplets",
        ),
        (
            vec!["train", "letters", "--epochs", "0", "--out", w],
            "--epochs",
        ),
        (
            vec!["train", "letters", "--members", "100000", "--out", w],
            "--members",
        ),
        (
            vec![
                "train",
                "peg",
                "--labels",
                "physics",
                "--thetas",
                "100000000",
                "--out",
                w,
            ],
            "--thetas",
        ),
        (
            vec!["experiments", "metric", "--seeds", "0", "--out", r],
            "--seeds",
        ),
        (vec!["tune", "--optimizer", "bo", "--batch", "0"], "batch"),
        (
            vec!["tune", "--optimizer", "bo", "--batch", "1000000"],
            "batch",
        ),
    ] {
        let err = fail(&args);
        assert!(err.contains(flag), "{args:?}: {err}");
    }
    assert!(!weights.exists());
}
