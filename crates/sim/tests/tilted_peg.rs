//! A peg into a tilted hole: the block turns with the axis, the insertion along the axis with
//! the tool turned along it goes in, the same insertion with the tool held vertical does not,
//! and the scripted demonstration turns the tool and inserts.

use std::path::PathBuf;

use lfd_core::pose::PoseTrajectory;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use sim::peg::{HoleBlock, PegClass, PegScene, PegTask, peg_pose_demo};

fn tilted(tilt: f64, heading: f64) -> HoleBlock {
    HoleBlock {
        tilt,
        tilt_heading: heading,
        ..HoleBlock::default()
    }
}

fn task(hole: HoleBlock) -> PegTask {
    let urdf =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda7/panda7.urdf");
    PegTask::new(&urdf, hole)
}

/// A minimum-jerk line along the axis from 15 cm out to 30 mm in, holding `orientation`.
fn along_axis(hole: &HoleBlock, orientation: UnitQuaternion<f64>) -> PoseTrajectory {
    let (from, to) = (hole.axis_point(-0.15), hole.axis_point(0.03));
    let line =
        lfd_core::Trajectory::min_jerk_line(from.coords.as_slice(), to.coords.as_slice(), 2.0, 201)
            .unwrap();
    let q = vec![orientation.into_inner(); line.len()];
    PoseTrajectory::new(line.times().to_vec(), line.positions().clone(), &q).unwrap()
}

#[test]
fn the_block_turns_with_the_axis() {
    let hole = tilted(20.0, 90.0);
    // leaning toward +y: the axis tips from z toward y
    let axis = hole.axis();
    assert!(
        (axis - Vector3::new(0.0, 20f64.to_radians().sin(), 20f64.to_radians().cos())).norm()
            < 1e-12
    );
    // the tool pointing into the hole
    let tool = hole.insertion_orientation() * Vector3::z();
    assert!((tool + axis).norm() < 1e-12);
    // every wall keeps its distance from the axis, and the mouth stays where it was
    for (_, pose) in hole.walls() {
        let (axial, radial) = hole.axial_and_radial(&Point3::from(pose.translation.vector));
        assert!((axial + 0.5 * hole.depth).abs() < 1e-12, "{axial}");
        assert!(radial > hole.hole_half_side(), "{radial}");
    }
    assert_eq!(hole.top_centre(), HoleBlock::default().top_centre());
    // upright: the walls of before, axis-aligned
    for (_, pose) in HoleBlock::default().walls() {
        assert_eq!(pose.rotation, UnitQuaternion::identity());
    }
}

#[test]
fn inserting_along_the_axis_needs_the_tool_turned_with_it() {
    let hole = tilted(20.0, 180.0);
    let aligned = PegScene::new(&task(hole))
        .unwrap()
        .run_poses(&along_axis(&hole, hole.insertion_orientation()), |_| {})
        .unwrap();
    assert_eq!(aligned.class, PegClass::Success, "{aligned:?}");
    assert!(aligned.axis_error < 1.0, "{aligned:?}");
    assert!(aligned.insertion_depth >= 0.02);
    let vertical = PegScene::new(&task(hole))
        .unwrap()
        .run_poses(&along_axis(&hole, sim::tool::peg_down()), |_| {})
        .unwrap();
    assert_ne!(vertical.class, PegClass::Success, "{vertical:?}");
}

#[test]
fn the_tilted_demonstration_turns_the_tool_and_inserts() {
    let hole = tilted(15.0, 180.0);
    let spec = sim::peg::PegDemoSpec {
        start: [0.35, -0.25, 0.30],
        duration: 4.0,
        rate: 100.0,
        hover: 0.06,
        wobble: 0.0015,
    };
    let demo = peg_pose_demo(&spec, &hole, 0.03, 0).unwrap();
    let q = demo.orientations();
    assert!(q[0].angle_to(&sim::tool::peg_down()) < 1e-12);
    assert!(q[q.len() - 1].angle_to(&hole.insertion_orientation()) < 1e-12);
    let outcome = PegScene::new(&task(hole))
        .unwrap()
        .run_poses(&demo, |_| {})
        .unwrap();
    assert_eq!(outcome.class, PegClass::Success, "{outcome:?}");
}

#[test]
fn the_tilted_suite_draws_tilts_in_its_ranges_and_no_pushing() {
    use sim::suite::{SetKind, Suite};
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let suite = Suite::load(&root.join("scenarios/suite-tilted.toml")).unwrap();
    assert!(suite.push_scenario(SetKind::Quick).unwrap().is_none());
    for (set, [lo, hi]) in [
        (SetKind::Quick, [0.0, 25.0]),
        (SetKind::Extrapolation, [25.0, 35.0]),
    ] {
        let (peg, _) = suite.peg_scenario(set).unwrap();
        assert!(peg.adapts_poses());
        let headings: Vec<f64> = peg
            .settings
            .iter()
            .map(|s| {
                let tilt = s.tilt.unwrap();
                assert!((lo..=hi).contains(&tilt), "{tilt}");
                s.tilt_heading.unwrap()
            })
            .collect();
        assert!(headings.iter().all(|h| (0.0..360.0).contains(h)));
        // headings all round, not one side
        assert!(headings.iter().any(|h| *h < 180.0) && headings.iter().any(|h| *h >= 180.0));
    }
    // the upright suite draws no tilt
    let upright = Suite::load(&root.join("scenarios/suite.toml")).unwrap();
    let (peg, _) = upright.peg_scenario(SetKind::Quick).unwrap();
    assert!(!peg.adapts_poses() && peg.settings.iter().all(|s| s.tilt.is_none()));
}
