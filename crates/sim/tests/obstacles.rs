//! Obstacles decided by rapier's contacts: the peg-pocket scenario's demonstration keeps the
//! limits its pocket implies and goes in, a path through the pocket's wall is an
//! `obstacle_contact` with its force, and the limits a scenario gives land where it says.

use std::path::PathBuf;

use lfd_core::Trajectory;
use sim::ScenarioFile;
use sim::peg::{PegClass, PegScenario, PegScene};
use sim::task::Task;

fn pocket_scenario() -> PegScenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/peg-pocket.toml");
    PegScenario::load(&path).unwrap()
}

#[test]
fn the_demonstration_keeps_the_pocket_limits_and_inserts() {
    let scenario = pocket_scenario();
    let demo = scenario.demonstration().unwrap();
    // the demonstration's own setting: its start, its hole
    let own = sim::peg::PegSetting {
        name: "own".into(),
        start: [demo.start()[0], demo.start()[1], demo.start()[2]],
        hole: None,
        tilt: None,
        tilt_heading: None,
        limits: Vec::new(),
        obstacles: Vec::new(),
    };
    let limits = scenario.limits(&own, std::slice::from_ref(&demo)).unwrap();
    assert_eq!(limits.limits.len(), 5, "above the rim, then the four sides");
    let v = limits.violation(&demo);
    assert!(
        v.position <= 1e-9,
        "the demonstration breaks its pocket: {v:?}"
    );
    let outcome = scenario.execute(&own, &demo, |_| {}).unwrap();
    assert_eq!(outcome.class, PegClass::Success, "{outcome:?}");
    assert!(outcome.obstacle_contact.is_none());
}

#[test]
fn a_path_through_a_wall_or_the_bar_is_an_obstacle_contact() {
    let scenario = pocket_scenario();
    let setting = &scenario.settings[0];
    let goal = scenario
        .hole_for(setting)
        .axis_point(scenario.task.insertion);
    // straight from the start to the goal: low and oblique, through the pocket's wall
    let n = 401;
    let straight =
        Trajectory::min_jerk_line(&setting.start, goal.coords.as_slice(), 4.0, n).unwrap();
    let outcome = scenario.execute(setting, &straight, |_| {}).unwrap();
    assert_eq!(outcome.class, PegClass::ObstacleContact, "{outcome:?}");
    let hit = outcome.obstacle_contact.as_ref().unwrap();
    assert!(hit.max_force > 0.0 && hit.time > 0.0, "{hit:?}");
    assert!(!outcome.success);
    // the same path in the plain scene (no obstacles) meets only the block
    let mut plain = scenario.task_for(setting);
    plain.obstacles.clear();
    let outcome = PegScene::new(&plain)
        .unwrap()
        .run(&straight, |_| {})
        .unwrap();
    assert_ne!(outcome.class, PegClass::ObstacleContact);
}

#[test]
fn file_limits_are_in_the_hole_coordinates_and_obey_the_switch() {
    let mut scenario = pocket_scenario();
    let demo = scenario.demonstration().unwrap();
    let setting = scenario.settings[0].clone();
    let limits = scenario
        .limits(&setting, std::slice::from_ref(&demo))
        .unwrap();
    assert_eq!(limits.limits.len(), 5, "the pocket's five");
    // a limit the file gives is in the hole's coordinates: z from the mouth
    let mut setting = setting;
    setting.limits.push(sim::obstacle::LimitSpec {
        bounds: Some("z>=0.25@0.9:1.6".into()),
        ..Default::default()
    });
    let limits = scenario
        .limits(&setting, std::slice::from_ref(&demo))
        .unwrap();
    let bar = &limits.limits[5];
    let mouth = scenario.hole_for(&setting).top_centre();
    assert!((bar.offset - (0.25 + mouth.z)).abs() < 1e-12, "{bar:?}");
    scenario.task.enforce_limits = false;
    assert!(
        scenario
            .limits(&setting, std::slice::from_ref(&demo))
            .unwrap()
            .is_empty()
    );
}
