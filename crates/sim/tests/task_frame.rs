//! Task frames: the peg frame carries the demonstration's vertical descent to a new hole, the
//! shape-preserving map puts it on a setting's start and goal, and the push frame points from
//! the block to the target.

use std::path::PathBuf;

use lfd_core::Trajectory;
use nalgebra::DVector;
use sim::ScenarioFile as _;
use sim::Task;
use sim::peg::PegScenario;
use sim::push::PushScenario;
use sim::task_frame::{FrameChoice, shape_map};

fn scenario(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}"))
}

/// Largest horizontal distance from the final point over the last `height` of the path
/// (walking back from the end while the path stays within `height` above the end).
fn final_descent_drift(t: &Trajectory, height: f64) -> f64 {
    let (p, end) = (t.positions(), t.end());
    let mut drift: f64 = 0.0;
    for k in (0..t.len()).rev() {
        if p[(2, k)] > end[2] + height {
            break;
        }
        drift = drift.max((p[(0, k)] - end[0]).hypot(p[(1, k)] - end[1]));
    }
    drift
}

#[test]
fn the_peg_frame_keeps_the_vertical_descent_at_a_new_hole() {
    let scenario = PegScenario::load(&scenario("peg.toml")).unwrap();
    let setting = scenario
        .settings
        .iter()
        .find(|s| s.name == "new_start_and_hole")
        .unwrap();
    let world = scenario.demonstrations().unwrap();
    let demo_frame = scenario.demo_frame(FrameChoice::Task, &world).unwrap();
    let demo = demo_frame.trajectory_to_frame(&world[0]).unwrap();
    let frame = scenario
        .setting_frame(FrameChoice::Task, &world, setting)
        .unwrap();
    let goal = scenario
        .hole_for(setting)
        .axis_point(scenario.task.insertion);
    let goal = DVector::from_column_slice(goal.coords.as_slice());

    // The demonstration carried by the frames alone ends at the new hole's goal, vertically.
    let carried = frame.trajectory_to_world(&demo).unwrap();
    assert!((carried.end() - &goal).norm() < 1e-12);
    let drift = final_descent_drift(&carried, 0.06);
    assert!(
        drift < 1e-4,
        "horizontal drift {drift:e} m over the last 6 cm"
    );

    // Turned so that the start's horizontal direction from the hole is the demonstration's in
    // the frame: the setting's start lies on the carried demonstration's bearing.
    let start = DVector::from_row_slice(&setting.start);
    let (a, b) = (&carried.start() - &goal, &start - &goal);
    let cross = a[0] * b[1] - a[1] * b[0];
    assert!(cross.abs() < 1e-12 && a[0] * b[0] + a[1] * b[1] > 0.0);

    // The shape-preserving map onto the setting starts and ends where asked, descent intact.
    let mapped = frame
        .trajectory_to_world(
            &shape_map(
                &demo,
                frame.point_to_frame(&start).as_slice(),
                frame.point_to_frame(&goal).as_slice(),
            )
            .unwrap(),
        )
        .unwrap();
    assert!((mapped.start() - &start).norm() < 1e-12);
    assert!((mapped.end() - &goal).norm() < 1e-12);
    let drift = final_descent_drift(&mapped, 0.06);
    assert!(
        drift < 1e-4,
        "horizontal drift {drift:e} m over the last 6 cm"
    );

    // In the world frame the coordinates are the world's.
    let world_frame = scenario.demo_frame(FrameChoice::World, &world).unwrap();
    assert_eq!(
        world_frame.trajectory_to_frame(&world[0]).unwrap(),
        world[0]
    );
}

#[test]
fn the_push_frame_points_from_the_block_to_the_target() {
    let scenario = PushScenario::load(&scenario("push.toml")).unwrap();
    let world = scenario.demonstrations().unwrap();
    let demo_frame = scenario.demo_frame(FrameChoice::Task, &world).unwrap();
    for setting in &scenario.settings {
        let frame = scenario
            .setting_frame(FrameChoice::Task, &world, setting)
            .unwrap();
        let target = frame.point_to_frame(&DVector::from_row_slice(&[
            setting.target[0],
            setting.target[1],
            0.0,
        ]));
        let length =
            (setting.target[0] - setting.block[0]).hypot(setting.target[1] - setting.block[1]);
        assert!((target - DVector::from_row_slice(&[length, 0.0, 0.0])).amax() < 1e-12);
    }
    // The demonstrations' strokes lie along the frame's x axis (up to the demonstrator's
    // spread) at the pushing height.
    for demo in &world {
        let end = demo_frame.trajectory_to_frame(demo).unwrap().end();
        assert!(end[1].abs() <= 2.0 * scenario.demo.stroke_spread, "{end}");
        assert!((end[2] - scenario.demo.push_height).abs() < 1e-9);
    }
}
