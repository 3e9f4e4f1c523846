//! `cargo xtask regress`: the quick scenario set meets the committed floors (this is how CI
//! guards task success rates), and sharded runs merge into the same records.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::workspace;

fn regress(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(workspace())
        .arg("regress")
        .args(args)
        .output()
        .expect("run xtask regress")
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("output written")).expect("JSON")
}

/// Records keyed by what identifies a run, with what it measured.
fn keyed(records: &serde_json::Value) -> Vec<(String, bool, String)> {
    let mut out: Vec<(String, bool, String)> = records
        .as_array()
        .expect("records")
        .iter()
        .map(|r| {
            (
                format!(
                    "{} {} {} {} {} {} {:.6e}",
                    r["weights"],
                    r["task"],
                    r["setting"],
                    r["kind"],
                    r["metric"],
                    r["optimizer"],
                    r["theta"]["k_h"].as_f64().unwrap_or(0.0)
                ),
                r["success"].as_bool().expect("success"),
                format!(
                    "{} {:.4}",
                    r["class"],
                    r["learned"].as_f64().unwrap_or(f64::NAN)
                ),
            )
        })
        .collect();
    out.sort();
    out
}

/// `scenarios/suite.toml` with `replacements` applied and base scenarios made absolute, written
/// into `dir`.
fn suite_variant(dir: &Path, replacements: &[(&str, &str)]) -> PathBuf {
    let scenarios = workspace().join("scenarios");
    let mut text = std::fs::read_to_string(scenarios.join("suite.toml")).unwrap();
    for (from, to) in replacements {
        assert!(text.contains(from), "suite.toml no longer has `{from}`");
        text = text.replace(from, to);
    }
    for base in ["peg.toml", "push.toml"] {
        text = text.replace(
            &format!("base = \"{base}\""),
            &format!("base = {:?}", scenarios.join(base)),
        );
    }
    let path = dir.join("suite.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn quick_set_meets_the_floors_and_shards_merge_into_the_same_records() {
    let dir = tempfile::tempdir().unwrap();
    let quick = dir.path().join("quick.json");
    let md = dir.path().join("quick.md");
    let out = regress(&[
        "--quick",
        "--json",
        quick.to_str().unwrap(),
        "--markdown",
        md.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "the quick set fell below a floor in scenarios/floors.toml or failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let report = read_json(&quick);
    let rates = report["rates"].as_array().unwrap();
    // task x metric {learned (letter weights), learned (the shipped physics weights), MSE/MLE}
    // x optimizer
    assert_eq!(rates.len(), 12, "{rates:?}");
    for r in rates {
        let (lo, hi) = (
            r["wilson95"][0].as_f64().unwrap(),
            r["wilson95"][1].as_f64().unwrap(),
        );
        let rate = r["rate"].as_f64().unwrap();
        assert!(lo <= rate && rate <= hi, "{r}");
        assert_eq!(r["runs"], 10);
    }
    // learned, learned (physics), MSE/MLE and Fréchet for each task
    assert_eq!(report["auc"].as_array().unwrap().len(), 8);
    let markdown = std::fs::read_to_string(&md).unwrap();
    assert!(markdown.contains("ROC AUC") && markdown.contains("McNemar"));
    // Per task: the attainable settings among the quick set's ten, and learned vs MSE/MLE per
    // optimizer.
    let ceilings = report["ceilings"].as_array().unwrap();
    assert_eq!(ceilings.len(), 2, "{ceilings:?}");
    for c in ceilings {
        assert_eq!(c["settings"], 10);
        assert_eq!(c["grid_runs"], 250);
        assert!(c["attainable"].as_u64().unwrap() <= 10);
    }
    let separations = report["separations"].as_array().unwrap();
    assert_eq!(separations.len(), 4, "{separations:?}");
    for p in separations {
        let value = p["p_value"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&value), "{p}");
    }

    // A one-setting suite with the same distributions draws the quick set's first setting;
    // run it in two shards and merge.
    let small_path = suite_variant(dir.path(), &[("quick = 10", "quick = 1")]);
    let mut shards = Vec::new();
    for shard in ["0/2", "1/2"] {
        let path = dir.path().join(format!("shard{}.json", &shard[..1]));
        let out = regress(&[
            "--quick",
            "--suite",
            small_path.to_str().unwrap(),
            "--random-thetas",
            "0",
            "--shard",
            shard,
            "--json",
            path.to_str().unwrap(),
        ]);
        assert!(
            out.status.code().is_some(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        shards.push(path);
    }
    let merged = dir.path().join("merged.json");
    let mut args = vec!["--json", merged.to_str().unwrap(), "--merge"];
    args.extend(shards.iter().map(|p| p.to_str().unwrap()));
    let out = regress(&args);
    assert!(
        out.status.code().is_some(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let merged: Vec<_> = keyed(&read_json(&merged)["records"])
        .into_iter()
        .filter(|(k, _, _)| k.contains("tuned"))
        .collect();
    assert_eq!(merged.len(), 12);
    let first: Vec<_> = keyed(&report["records"])
        .into_iter()
        .filter(|(k, _, _)| k.contains("-quick-00") && k.contains("tuned"))
        .collect();
    assert_eq!(merged, first);

    let empty = dir.path().join("empty.json");
    std::fs::write(&empty, r#"{"records": []}"#).unwrap();
    let out = regress(&["--merge", empty.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("`records` is empty"));

    let bad = regress(&["--quick", "--shard", "3/2"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--shard must be I/N"));
}

/// The iiwa 14 suite meets its own floors (`robot = "iiwa14"` in scenarios/floors.toml), and
/// those floors hold it: raised above what it measured, the same records fail naming the arm.
#[test]
fn iiwa_quick_set_meets_its_floors() {
    let dir = tempfile::tempdir().unwrap();
    let quick = dir.path().join("iiwa.json");
    let out = regress(&[
        "--quick",
        "--suite",
        "scenarios/suite-iiwa.toml",
        "--json",
        quick.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "the iiwa quick set fell below a floor in scenarios/floors.toml or failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let report = read_json(&quick);
    let rates = report["rates"].as_array().unwrap();
    assert_eq!(rates.len(), 12, "{rates:?}");
    assert!(rates.iter().all(|r| r["robot"] == "iiwa14"), "{rates:?}");

    let floors = std::fs::read_to_string(workspace().join("scenarios/floors.toml")).unwrap();
    let iiwa_floors = floors.matches("robot = \"iiwa14\"").count();
    assert!(iiwa_floors >= 10, "{iiwa_floors} iiwa floors");
    let strict = dir.path().join("strict.toml");
    std::fs::write(
        &strict,
        "[[floor]]\nrobot = \"iiwa14\"\ntask = \"peg\"\nset = \"quick\"\nmetric = \"mse\"\n\
         optimizer = \"gd\"\nmin_success = 0.9\n",
    )
    .unwrap();
    let out = regress(&[
        "--merge",
        quick.to_str().unwrap(),
        "--floors",
        strict.to_str().unwrap(),
    ]);
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!out.status.success(), "{said}");
    assert!(said.contains("iiwa14 peg quick task mse gd"), "{said}");
}

/// The tilted-hole suite (tilts 0-25 degrees, headings all round) meets its floors
/// (`task = "peg_tilted"` in scenarios/floors.toml), with ceilings and McNemar lines, and a
/// floor raised above what it measured fails naming the task.
#[test]
fn tilted_quick_set_meets_its_floors() {
    let dir = tempfile::tempdir().unwrap();
    let quick = dir.path().join("tilted.json");
    let md = dir.path().join("tilted.md");
    let out = regress(&[
        "--quick",
        "--suite",
        "scenarios/suite-tilted.toml",
        "--json",
        quick.to_str().unwrap(),
        "--markdown",
        md.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "the tilted quick set fell below a floor in scenarios/floors.toml or failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let report = read_json(&quick);
    let rates = report["rates"].as_array().unwrap();
    // the peg only: learned and MSE by each optimizer
    assert_eq!(rates.len(), 4, "{rates:?}");
    assert!(rates.iter().all(|r| r["task"] == "peg_tilted"), "{rates:?}");
    let ceilings = report["ceilings"].as_array().unwrap();
    assert_eq!(ceilings.len(), 1);
    assert_eq!(ceilings[0]["grid_runs"], 250);
    let markdown = std::fs::read_to_string(&md).unwrap();
    assert!(
        markdown.contains("peg_tilted quick task bo: learned"),
        "{markdown}"
    );
    let floors = std::fs::read_to_string(workspace().join("scenarios/floors.toml")).unwrap();
    assert!(floors.matches("task = \"peg_tilted\"").count() >= 2);
    let strict = dir.path().join("strict.toml");
    std::fs::write(
        &strict,
        "[[floor]]\ntask = \"peg_tilted\"\nset = \"quick\"\nmetric = \"learned\"\n\
         optimizer = \"gd\"\nmin_success = 0.9\n",
    )
    .unwrap();
    let out = regress(&[
        "--merge",
        quick.to_str().unwrap(),
        "--floors",
        strict.to_str().unwrap(),
    ]);
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!out.status.success(), "{said}");
    assert!(
        said.contains("panda7 peg_tilted quick task learned gd"),
        "{said}"
    );
}

#[test]
fn physics_labelled_training_writes_weights_a_task_can_load() {
    let dir = tempfile::tempdir().unwrap();
    // A small suite: 5 training settings, 2 extrapolation settings, 6 Theta each (with 4, no
    // setting need have both a success and a failure, and then there is nothing to train on).
    let suite = suite_variant(
        dir.path(),
        &[
            ("training = 60", "training = 5"),
            ("extrapolation = 20", "extrapolation = 2"),
        ],
    );
    let weights = dir.path().join("peg-physics.safetensors");
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(workspace())
        .args([
            "train",
            "peg",
            "--labels",
            "physics",
            "--suite",
            suite.to_str().unwrap(),
            "--thetas",
            "6",
            "--epochs",
            "2",
            "--out",
            weights.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["labels"], "physics");
    assert_eq!(report["runs"]["training"], 30);
    assert!(report["triplets"]["train"].as_u64().unwrap() > 0);
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("peg-physics.safetensors.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(meta["config"]["dim"], 3);

    // The weights drive a task: `sim peg` tunes with them.
    let sim = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(workspace())
        .args([
            "sim",
            "peg",
            "--metric",
            "learned",
            "--iters",
            "12",
            "--weights",
            weights.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );

    let no_labels = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["train", "peg"])
        .output()
        .unwrap();
    assert!(!no_labels.status.success());
    assert!(String::from_utf8_lossy(&no_labels.stderr).contains("--labels physics"));
}

/// The report without what a rerun cannot repeat (wall times).
fn without_wall_times(mut value: serde_json::Value) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                map.retain(|k, _| !k.contains("wall_seconds"));
                map.values_mut().for_each(strip);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut value);
    value
}

/// A run with the perturbation suite, killed midway and resumed, reports what an
/// uninterrupted run does.
#[test]
fn a_killed_run_resumes_to_the_uninterrupted_report() {
    let dir = tempfile::tempdir().unwrap();
    let suite = suite_variant(dir.path(), &[("quick = 10", "quick = 1")]);
    let common = [
        "--quick",
        "--suite",
        suite.to_str().unwrap(),
        "--random-thetas",
        "0",
        "--floors",
        "/dev/null",
        "--perturb",
    ];
    let whole = dir.path().join("whole.json");
    let whole_journal = dir.path().join("whole.jsonl");
    let mut args = common.to_vec();
    args.extend([
        "--journal",
        whole_journal.to_str().unwrap(),
        "--json",
        whole.to_str().unwrap(),
    ]);
    let out = regress(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = read_json(&whole);
    let jobs = report["records"].as_array().unwrap().len();
    // per task: learned (letter and physics weights) and MSE/MLE, by BO and GD, each beside
    // its runs under the ten declared perturbations
    let perturbations = report["perturbations"].as_array().unwrap();
    assert_eq!(perturbations.len(), 12, "{perturbations:?}");
    for row in perturbations {
        assert_eq!(row["nominal_runs"], 1);
        let perturbed = row["perturbed"].as_array().unwrap();
        assert_eq!(perturbed.len(), 10, "{row}");
        assert!(perturbed.iter().all(|p| p["runs"] == 1), "{row}");
    }

    let journal = dir.path().join("killed.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(workspace())
        .arg("regress")
        .args(common)
        .args(["--journal", journal.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let lines = |p: &Path| std::fs::read_to_string(p).map_or(0, |t| t.lines().count());
    while lines(&journal) < 1 + jobs / 3 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it was killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let finished = lines(&journal) - 1;
    assert!(finished < jobs, "killed midway: {finished} of {jobs} jobs");

    let resumed = dir.path().join("resumed.json");
    let mut args = common.to_vec();
    args.extend([
        "--resume",
        journal.to_str().unwrap(),
        "--json",
        resumed.to_str().unwrap(),
    ]);
    let out = regress(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains(&format!("of {jobs} jobs finished before")),
        "{stderr}"
    );
    assert_eq!(lines(&journal), 1 + jobs, "every job journalled once");
    assert_eq!(
        without_wall_times(read_json(&resumed)),
        without_wall_times(read_json(&whole))
    );

    // a journal resumes only the run that wrote it
    let mut args = common.to_vec();
    args[4] = "1";
    args.extend(["--resume", journal.to_str().unwrap()]);
    let out = regress(&args);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("another run"));
}
