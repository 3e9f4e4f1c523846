//! Pushing decided by friction and contacts: a push through the block's centre carries it to the
//! target; a path beside the block leaves it where it was.

use std::path::PathBuf;

use nalgebra::{DMatrix, Vector3};
use sim::push::{PushBlock, PushClass, PushOutcome, PushScene, PushTask};

/// Tip height while pushing: below the block's top, above the table.
const PUSH_HEIGHT: f64 = 0.02;

fn urdf() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda7/panda7.urdf")
}

/// Lowers the tool behind the block, pushes along +x by `push` metres with a lateral `offset`
/// of the whole path, in `duration` seconds, at 100 Hz.
fn push_path(block: &PushBlock, push: f64, offset: f64, duration: f64) -> lfd_core::Trajectory {
    let behind = Vector3::new(
        block.centre[0] - 0.5 * block.side - 0.03,
        block.centre[1] + offset,
        PUSH_HEIGHT,
    );
    let above = behind + Vector3::new(0.0, 0.0, 0.1);
    let end = behind + Vector3::new(push + 0.03, 0.0, 0.0);
    let n = (duration * 100.0) as usize + 1;
    let times = lfd_core::Trajectory::uniform_times(0.0, duration, n);
    let m = lfd_core::trajectory::min_jerk;
    let positions = DMatrix::from_fn(3, n, |r, c| {
        let s = times[c] / duration;
        let p = if s < 0.3 {
            above + (behind - above) * m(s / 0.3)
        } else {
            behind + (end - behind) * m((s - 0.3) / 0.7)
        };
        p[r]
    });
    lfd_core::Trajectory::from_positions(times, positions).unwrap()
}

fn run(offset: f64) -> PushOutcome {
    let block = PushBlock::default();
    let push = 0.12;
    let target = [block.centre[0] + push, block.centre[1]];
    let mut scene = PushScene::new(&PushTask::new(&urdf(), block, target)).unwrap();
    let outcome = scene
        .run(&push_path(&block, push, offset, 3.0), |_| {})
        .unwrap();
    println!("offset {offset}: {outcome:?}");
    outcome
}

#[test]
fn a_push_through_the_centre_reaches_the_target() {
    let outcome = run(0.0);
    assert_eq!(outcome.class, PushClass::Success, "{outcome:?}");
    assert!(outcome.contact_steps > 100);
    assert!(outcome.tilt < 0.2);
}

#[test]
fn a_path_beside_the_block_misses_it() {
    let outcome = run(0.06);
    assert!(
        matches!(outcome.class, PushClass::Missed | PushClass::LostContact),
        "{outcome:?}"
    );
    assert!(outcome.target_error > 0.1);
}
