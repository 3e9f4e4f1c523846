//! Scenario files: the shipped one loads; malformed ones name the file and field.

use std::path::{Path, PathBuf};

use sim::ScenarioFile as _;
use sim::peg::PegScenario;

fn shipped() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/peg.toml")
}

fn error_of(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    PegScenario::load(&path).unwrap_err().to_string()
}

#[test]
fn the_shipped_scenario_loads_and_its_demo_ends_with_a_vertical_descent() {
    let scenario = PegScenario::load(&shipped()).unwrap();
    assert_eq!(scenario.settings.len(), 2);
    assert!(
        scenario.robot.urdf.exists(),
        "{}",
        scenario.robot.urdf.display()
    );
    let demo = scenario.demonstration().unwrap();
    assert_eq!(demo.dim(), 3);
    let p = demo.positions();
    let n = demo.len();
    let top = scenario.hole.axis_point(0.0);
    let end = demo.end();
    assert!((end[2] - (top.z - scenario.task.insertion)).abs() < 1e-9);
    // every sample below the hover height lies on the hole's axis
    for k in 0..n {
        if p[(2, k)] < top.z + scenario.demo.hover - 1e-6 {
            assert!(
                (p[(0, k)] - top.x).abs() < 1e-9 && (p[(1, k)] - top.y).abs() < 1e-9,
                "sample {k}"
            );
        }
    }
    // the same seed gives the same demonstration, another seed another one
    assert_eq!(scenario.demonstration().unwrap(), demo);
    let mut other = scenario.clone();
    other.seed += 1;
    assert_ne!(other.demonstration().unwrap(), demo);
}

#[test]
fn malformed_scenarios_name_the_file_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped()).unwrap();
    let e = error_of(dir.path(), "syntax.toml", "seed = [");
    assert!(e.contains("syntax.toml"), "{e}");
    let e = error_of(
        dir.path(),
        "unknown.toml",
        &text.replace("[hole]", "[hole]\nradius = 3"),
    );
    assert!(
        e.contains("unknown.toml") && e.contains("field `hole.radius`"),
        "{e}"
    );
    let e = error_of(
        dir.path(),
        "depth.toml",
        &text.replace("insertion = 0.03", "insertion = 0.05"),
    );
    assert!(e.contains("task.insertion"), "{e}");
    let e = error_of(
        dir.path(),
        "start.toml",
        &text.replace("start = [0.30, 0.25, 0.35]", "start = [0.30, 0.25, 0.01]"),
    );
    assert!(e.contains("settings[0].start"), "{e}");
    let e = error_of(
        dir.path(),
        "nan.toml",
        &text.replace("clearance = 0.0005", "clearance = nan"),
    );
    assert!(e.contains("nan.toml") && e.contains("hole"), "{e}");
    for friction in ["nan", "-0.4", "inf"] {
        let e = error_of(
            dir.path(),
            "friction.toml",
            &text.replace("friction = 0.4", &format!("friction = {friction}")),
        );
        assert!(e.contains("friction.toml") && e.contains("friction"), "{e}");
    }
    let e = error_of(
        dir.path(),
        "clearance.toml",
        &text.replace("clearance = 0.0005", "clearance = -0.0005"),
    );
    assert!(e.contains("field `hole.clearance`"), "{e}");
    let e = error_of(
        dir.path(),
        "effector.toml",
        &text
            .replace(
                "../assets",
                shipped()
                    .parent()
                    .unwrap()
                    .join("../assets")
                    .to_str()
                    .unwrap(),
            )
            .replace("end_effector = \"peg_tip\"", "end_effector = \"flange\""),
    );
    assert!(
        e.contains("field `robot.end_effector`") && e.contains("no link named `flange`"),
        "{e}"
    );
    let iiwa = std::fs::read_to_string(shipped().with_file_name("peg-iiwa.toml")).unwrap();
    let e = error_of(
        dir.path(),
        "wide.toml",
        &iiwa
            .replace(
                "../assets",
                shipped()
                    .parent()
                    .unwrap()
                    .join("../assets")
                    .to_str()
                    .unwrap(),
            )
            .replace("width = 0.02", "width = 0.022"),
    );
    assert!(
        e.contains("field `tool.width`") && e.contains("wider"),
        "{e}"
    );
    let missing = dir.path().join("missing.toml");
    let e = PegScenario::load(&missing).unwrap_err().to_string();
    assert!(e.contains("missing.toml"), "{e}");
}
