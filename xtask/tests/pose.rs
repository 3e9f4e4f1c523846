//! Pose demonstrations on the command line: `adapt` and `tune` with `--poses`, as a user would.

mod common;

use common::{fail, json};
use lfd_core::pose::pour_demos;

fn pour_file(dir: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("pour.csv");
    lfd_core::io::csv::write_poses(&path, &pour_demos(4, 3).unwrap()).unwrap();
    path
}

// the cup carried 20 cm left, turned to face the new bowl and tipped further
const END: &str = "0.4,0.3,0.3/0.3,0.5,0.3,0.7550";

#[test]
fn adapt_a_pose_dmp_writes_poses_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let demos = pour_file(dir.path());
    let (out, png) = (dir.path().join("out.csv"), dir.path().join("pour.png"));
    let v = json(&[
        "adapt",
        "--demos",
        demos.to_str().unwrap(),
        "--poses",
        "--end",
        END,
        "--kh",
        "2000",
        "--lambda",
        "1e-4",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(v["dim"], 6);
    assert!(
        v["orientation_errors"]["end"].as_f64().unwrap() < 1e-9,
        "{v}"
    );
    assert!(v["orientation_errors"]["start"].as_f64().unwrap() < 1e-9);
    assert!(v["constraint_errors"]["end"].as_f64().unwrap() < 1e-3);
    let poses = lfd_core::io::load_poses(&out).unwrap();
    let last = poses[0].len() - 1;
    let goal =
        nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(0.3, 0.5, 0.3, 0.7550));
    assert!(poses[0].orientations()[last].angle_to(&goal) < 1e-6);
    for figure in [
        "pour.png",
        "pour-orientation.png",
        "pour-orientation-xz.png",
    ] {
        assert!(dir.path().join(figure).exists(), "{figure} missing");
    }
}

#[test]
fn tune_a_pose_kmp_through_a_via_pose() {
    let dir = tempfile::tempdir().unwrap();
    let demos = pour_file(dir.path());
    let v = json(&[
        "tune",
        "--demos",
        demos.to_str().unwrap(),
        "--poses",
        "--model",
        "kmp",
        "--n-demos",
        "4",
        "--metric",
        "mle",
        "--iters",
        "20",
        "--via",
        "1.5:0.5,0,0.33/0.9,0.3,0.2,0.2449",
        "--end",
        END,
        "--json",
    ]);
    assert!(v["best_cost"].as_f64().unwrap() <= v["initial_cost"].as_f64().unwrap());
    let via = v["orientation_errors"]["via"][0].as_f64().unwrap();
    assert!(via < 1e-3, "via orientation missed by {via} rad");
    assert!(v["orientation_errors"]["end"].as_f64().unwrap() < 1e-3);
}

#[test]
fn pour_writes_pose_demonstrations_the_loader_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pour.csv");
    common::succeed(&[
        "pour",
        "--count",
        "3",
        "--seed",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    let poses = lfd_core::io::load_poses(&out).unwrap();
    assert_eq!(poses.len(), 3);
    let same = pour_demos(3, 2).unwrap();
    for (a, b) in poses.iter().zip(&same) {
        let last = a.len() - 1;
        assert!(a.orientations()[last].angle_to(&b.orientations()[last]) < 1e-12);
    }
}

#[test]
fn bad_poses_are_refused_naming_what_to_fix() {
    let dir = tempfile::tempdir().unwrap();
    let demos = pour_file(dir.path());
    let d = demos.to_str().unwrap();
    let err = fail(&[
        "adapt",
        "--demos",
        d,
        "--poses",
        "--end",
        "0.4,0.3,0.3/0.3,0.5,0.3,0.75",
    ]);
    assert!(
        err.contains("norm") && err.contains("unit quaternion"),
        "{err}"
    );
    let err = fail(&["adapt", "--demos", d, "--poses", "--end", "0.4,0.3,0.3"]);
    assert!(err.contains("X,Y,Z/QW,QX,QY,QZ"), "{err}");
    // a position file read as poses
    let letters = dir.path().join("a.csv");
    lfd_core::io::csv::write(
        &letters,
        &lfd_core::letters::letter_demos('A', 1, 0).unwrap(),
    )
    .unwrap();
    let err = fail(&["adapt", "--demos", letters.to_str().unwrap(), "--poses"]);
    assert!(err.contains("qw"), "{err}");
}
