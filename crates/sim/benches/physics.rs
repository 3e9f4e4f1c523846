//! Real-time factor of the peg scene: the arm tracks a 2 s descent into the hole at 1 kHz
//! (IK, gravity term and servo update every tick) plus 0.5 s settling, 2500 steps in all.
//! Real-time factor = 2.5 s / the measured time per episode.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use sim::peg::{HoleBlock, PegScene, PegTask};

fn descent(task: &PegTask) -> lfd_core::Trajectory {
    let target = task.hole.axis_point(0.03);
    let n = 201;
    let times = lfd_core::Trajectory::uniform_times(0.0, 2.0, n);
    let positions = DMatrix::from_fn(3, n, |r, c| {
        let s = times[c] / 2.0;
        let m = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        target[r] + if r == 2 { 0.15 * (1.0 - m) } else { 0.0 }
    });
    lfd_core::Trajectory::from_positions(times, positions).expect("valid path")
}

fn bench(c: &mut Criterion) {
    let urdf =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda7/panda7.urdf");
    let task = PegTask::new(&urdf, HoleBlock::default());
    let path = descent(&task);
    let mut group = c.benchmark_group("physics");
    group.sample_size(10);
    group.bench_function("peg_episode_2500_steps", |b| {
        b.iter(|| {
            let mut scene = PegScene::new(&task).expect("scene");
            let outcome = scene.run(&path, |_| {}).expect("episode");
            assert!(outcome.success);
        })
    });
    group.bench_function("scene_build", |b| {
        b.iter(|| PegScene::new(&task).expect("scene"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
