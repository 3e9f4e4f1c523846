//! The cluster recipes in `deploy/` run exactly the commands they hold: the Kubernetes Indexed
//! Job's and the Slurm array's shard command, run here for N = 4, and their merge command give
//! the records and report of one single-machine run.

mod common;

use std::path::Path;

use common::{shell, workspace};

/// The one line of `file` that starts (after YAML list dashes and blanks) with `xtask regress`
/// and contains `marker`.
fn command_in(file: &str, marker: &str) -> String {
    let text = std::fs::read_to_string(workspace().join(file)).expect("recipe");
    let lines: Vec<&str> = text
        .lines()
        .map(|l| l.trim().trim_start_matches("- ").trim())
        .filter(|l| l.starts_with("xtask regress") && l.contains(marker))
        .collect();
    assert_eq!(
        lines.len(),
        1,
        "{file}: one `xtask regress … {marker}` line"
    );
    lines[0].to_string()
}

/// Runs `command` through `sh -c` in the workspace with `env`, `xtask` being the built binary
/// and `/results` the folder `results`.
fn run(command: &str, env: &[(&str, String)], results: &Path) -> std::process::Output {
    let script = command
        .replacen("xtask", "\"$XTASK\"", 1)
        .replace("/results", results.to_str().unwrap());
    let mut exports = String::new();
    for (name, value) in env {
        exports.push_str(&format!("export {name}='{value}'; "));
    }
    shell(&format!(
        "cd '{}' && {exports}{script}",
        workspace().display()
    ))
}

/// The report without wall times, records sorted: what two runs of the same jobs must share.
fn comparable(path: &Path) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                map.retain(|k, _| !k.contains("second") && !k.contains("wall"));
                map.values_mut().for_each(strip);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    strip(&mut v);
    if let Some(records) = v.get_mut("records").and_then(|r| r.as_array_mut()) {
        records.sort_by_key(|r| r.to_string());
    }
    v
}

#[test]
fn cluster_recipes_shard_and_merge_into_the_single_machine_report() {
    let dir = tempfile::tempdir().unwrap();
    // two settings per task, one random Theta each: small enough for a test, 4 shards of work
    let scenarios = workspace().join("scenarios");
    let mut suite = std::fs::read_to_string(scenarios.join("suite.toml")).unwrap();
    suite = suite.replace("quick = 10", "quick = 2");
    for base in ["peg.toml", "push.toml"] {
        suite = suite.replace(
            &format!("base = \"{base}\""),
            &format!("base = {:?}", scenarios.join(base)),
        );
    }
    let suite_path = dir.path().join("suite.toml");
    std::fs::write(&suite_path, suite).unwrap();
    let regress_args = format!("--quick --suite {} --random-thetas 1", suite_path.display());

    let single = dir.path().join("single.json");
    let out = run(
        &format!("xtask regress {regress_args} --json {}", single.display()),
        &[],
        dir.path(),
    );
    assert!(single.exists(), "{}", String::from_utf8_lossy(&out.stderr));
    let expected = comparable(&single);

    let recipes = [
        (
            "kubernetes",
            command_in("deploy/kubernetes/regress-shards.yaml", "--shard"),
            command_in("deploy/kubernetes/regress-merge.yaml", "--merge"),
        ),
        (
            "slurm",
            command_in("deploy/slurm/regress.sbatch", "--shard"),
            command_in("deploy/slurm/merge.sbatch", "--merge"),
        ),
    ];
    for (engine, shard_command, merge_command) in recipes {
        let results = dir.path().join(engine);
        std::fs::create_dir_all(&results).unwrap();
        for index in 0..4 {
            let env = [
                ("REGRESS_ARGS", regress_args.clone()),
                ("RESULTS", results.display().to_string()),
                ("SHARDS", "4".to_string()),
                ("JOB_COMPLETION_INDEX", index.to_string()),
                ("SLURM_ARRAY_TASK_ID", index.to_string()),
                ("SLURM_ARRAY_TASK_COUNT", "4".to_string()),
            ];
            let out = run(&shard_command, &env, &results);
            let shard = results.join(format!("shard-{index}.json"));
            assert!(
                shard.exists(),
                "{engine} shard {index}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let env = [
            ("REGRESS_ARGS", regress_args.clone()),
            ("RESULTS", results.display().to_string()),
        ];
        let out = run(&merge_command, &env, &results);
        let merged = results.join("merged.json");
        assert!(
            merged.exists() && results.join("report.md").exists(),
            "{engine} merge: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            comparable(&merged),
            expected,
            "{engine}: the merged shards differ from the single-machine run"
        );
    }
}
