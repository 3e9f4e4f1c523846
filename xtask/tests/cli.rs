//! The command line as a user runs it.

use std::process::Command;

fn xtask(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .output()
        .expect("run xtask")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = xtask(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn adapt_dmp_json_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("a.csv");
    let png = dir.path().join("a.png");
    let v = json(&[
        "adapt",
        "--model",
        "dmp",
        "--letter",
        "A",
        "--start",
        "-3,-12",
        "--end",
        "12,-2",
        "--kh",
        "2000",
        "--lambda",
        "1e-4",
        "--json",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(v["model"], "dmp");
    assert_eq!(v["dim"], 2);
    assert_eq!(v["n_points"], 200);
    assert_eq!(v["theta"]["k_h"], 2000.0);
    assert!(v["constraint_errors"]["end"].as_f64().unwrap() < 0.1);
    assert!(v["costs"]["mse"].as_f64().unwrap() > 0.0);
    assert!(v["costs"]["frechet"].as_f64().unwrap() > 0.0);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t,x,y,vx,vy\n"));
    assert_eq!(text.lines().count(), 201);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

#[test]
fn adapt_kmp_from_a_mat_file_with_via_points() {
    let dir = tempfile::tempdir().unwrap();
    let out = xtask(&[
        "letters",
        "--letters",
        "G",
        "--format",
        "mat",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mat = dir.path().join("G.mat");
    let v = json(&[
        "adapt",
        "--model",
        "kmp",
        "--demos",
        mat.to_str().unwrap(),
        "--via",
        "0.25:-1,6",
        "--via",
        "1.2:8,-4",
        "--start",
        "8,10",
        "--end",
        "-3,1",
        "--json",
    ]);
    assert_eq!(v["model"], "kmp");
    assert_eq!(v["n_points"], 400);
    let via = v["constraint_errors"]["via"].as_array().unwrap();
    assert_eq!(via.len(), 2);
    assert!(via.iter().all(|e| e.as_f64().unwrap() < 0.1), "{via:?}");
    assert!(v["costs"]["mle"].as_f64().unwrap() > 0.0);
}

#[test]
fn bad_inputs_fail_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t,x,y\n0,1,oops\n").unwrap();
    let out = xtask(&["adapt", "--demos", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv") && err.contains("line 2") && err.contains("`y`"),
        "{err}"
    );

    let out = xtask(&["adapt", "--model", "kmp", "--via", "3.5:0,0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("outside"));

    let out = xtask(&["adapt", "--start", "1,2,3"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("dimension"));

    let csv = dir.path().join("never.csv");
    let out = xtask(&["adapt", "--kh", "-1", "--out", csv.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("k_h"));
    assert!(!csv.exists(), "no output file after a failure");
}
