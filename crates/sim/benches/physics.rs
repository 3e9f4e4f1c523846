//! Real-time factor of the peg scene: the arm tracks a 2 s descent into the hole at 1 kHz
//! (IK, gravity term and servo update every tick) plus 0.5 s settling, 2500 steps in all.
//! Real-time factor = 2.5 s / the measured time per episode. `_two_substeps` runs the same
//! episode with the world settings before 2026-12-19.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use sim::peg::{HoleBlock, PegScene, PegTask};

fn descent(task: &PegTask) -> lfd_core::Trajectory {
    let target = task.hole.axis_point(0.03);
    let above = target + nalgebra::Vector3::new(0.0, 0.0, 0.15);
    lfd_core::Trajectory::min_jerk_line(above.coords.as_slice(), target.coords.as_slice(), 2.0, 201)
        .expect("valid path")
}

fn bench(c: &mut Criterion) {
    let urdf =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda7/panda7.urdf");
    let task = PegTask::new(&urdf, HoleBlock::default());
    let path = descent(&task);
    let mut group = c.benchmark_group("physics");
    group.sample_size(10);
    // the shipped settings (one substep, two solver passes) and the ones before 2026-12-19
    // (two substeps, one pass), so that both are measured in the same sitting
    let mut two_substeps = task.clone();
    two_substeps.physics.solver_iterations = 2;
    two_substeps.physics.pgs_iterations = 1;
    for (name, task) in [
        ("peg_episode_2500_steps", &task),
        ("peg_episode_2500_steps_two_substeps", &two_substeps),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut scene = PegScene::new(task).expect("scene");
                let outcome = scene.run(&path, |_| {}).expect("episode");
                assert!(outcome.success);
            })
        });
    }
    group.bench_function("scene_build", |b| {
        b.iter(|| PegScene::new(&task).expect("scene"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
