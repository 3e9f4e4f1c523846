//! The learned metric: invariance to a common similarity transform, gradient against finite
//! differences, weights round trip and metadata checks.

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr;
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::letters::letter_demos;
use lfd_core::{Constraints, GpDmp, Theta, Trajectory, ViaPoint, Waypoint};
use nalgebra::{DMatrix, dvector};
use siamese::encoder::{EncoderMetadata, FORMAT, Normalisation};
use siamese::{Encoder, EncoderConfig, FrameKind, LearnedMetric, SiameseError};

fn transformed(t: &Trajectory, scale: f64, shift: [f64; 2]) -> Trajectory {
    let p = DMatrix::from_fn(2, t.len(), |d, k| t.positions()[(d, k)] * scale + shift[d]);
    Trajectory::new(t.times().to_vec(), p, t.velocities() * scale).unwrap()
}

/// Metadata of the letters architecture for weights that were not trained.
fn metadata(seed: u64, members: usize) -> EncoderMetadata {
    EncoderMetadata {
        format: FORMAT.into(),
        config: EncoderConfig::letters(),
        normalisation: Normalisation::current(siamese::FrameKind::Demo),
        seed,
        data_hash: "test".into(),
        validation_accuracy: 0.0,
        extrapolation_accuracy: Some(0.0),
        train_letters: "BC".into(),
        heldout_letters: "AG".into(),
        triplets: 0,
        epochs: 0,
        members,
        demos: None,
    }
}

/// Replaces the metadata file beside the weights at `path` with `meta`.
fn write_metadata(path: &std::path::Path, meta: &EncoderMetadata) {
    std::fs::write(
        siamese::encoder::metadata_path(path),
        serde_json::to_string(meta).unwrap(),
    )
    .unwrap();
}

fn adapted() -> (Trajectory, Trajectory) {
    let demo = letter_demos('G', 1, 3).unwrap().remove(0);
    let dmp = GpDmp::fit(&demo).unwrap();
    let out = dmp
        .adapt(
            Theta::new(300.0, 0.01),
            &dvector![9.0, 7.0],
            &dvector![3.0, -2.0],
        )
        .unwrap();
    (demo, out)
}

/// The autograd gradient `(gp, gv)` along the direction `(dp, dv)` against a central difference.
fn assert_directional_derivative(
    m: &LearnedMetric,
    out: &Trajectory,
    (gp, gv): (&DMatrix<f64>, &DMatrix<f64>),
    (dp, dv): (&DMatrix<f64>, &DMatrix<f64>),
) {
    let exact = gp.dot(dp) + gv.dot(dv);
    let h = 1e-2; // f32 network: a step large enough for single-precision rounding
    let at = |s: f64| {
        let t = Trajectory::new(
            out.times().to_vec(),
            out.positions() + dp * (s * h),
            out.velocities() + dv * (s * h),
        )
        .unwrap();
        m.cost(&t).unwrap()
    };
    let fd = (at(1.0) - at(-1.0)) / (2.0 * h);
    assert!(
        (fd - exact).abs() <= 2e-2 * exact.abs().max(1e-3),
        "fd {fd} vs autograd {exact}"
    );
}

#[test]
fn cost_is_invariant_to_a_common_translation_and_scale() {
    let enc = Encoder::new(EncoderConfig::letters(), 5).unwrap();
    let (demo, out) = adapted();
    let l = LearnedMetric::new(&enc, &demo).unwrap().cost(&out).unwrap();
    let (d2, o2) = (
        transformed(&demo, 0.01, [3.0, -40.0]),
        transformed(&out, 0.01, [3.0, -40.0]),
    );
    let l2 = LearnedMetric::new(&enc, &d2).unwrap().cost(&o2).unwrap();
    assert!((l - l2).abs() < 1e-4 * l.max(1.0), "{l} vs {l2}");
    assert!(
        LearnedMetric::new(&enc, &demo)
            .unwrap()
            .cost(&demo)
            .unwrap()
            < 1e-3
    );
}

#[test]
fn gradient_matches_finite_differences() {
    let enc = Encoder::new(EncoderConfig::letters(), 5).unwrap();
    let (demo, out) = adapted();
    let m = LearnedMetric::new(&enc, &demo).unwrap();
    let (l, gp, gv) = m.cost_and_gradient(&out).unwrap();
    assert!((l - m.cost(&out).unwrap()).abs() < 1e-4);
    // directional derivative along a smooth perturbation of positions and velocities
    let n = out.len();
    let dp = DMatrix::from_fn(2, n, |d, k| ((k as f64 / 20.0) + d as f64).sin());
    let dv = DMatrix::from_fn(2, n, |d, k| ((k as f64 / 15.0) - d as f64).cos());
    assert_directional_derivative(&m, &out, (&gp, &gv), (&dp, &dv));
}

#[test]
fn three_d_trajectories_are_scored_over_the_coordinate_planes_with_exact_gradients() {
    let enc = Encoder::new(EncoderConfig::letters(), 5).unwrap();
    let (demo2, out2) = adapted();
    // Lift both into 3-D with a third coordinate that varies smoothly along the path.
    let lift = |t: &Trajectory| {
        let n = t.len();
        let p = DMatrix::from_fn(3, n, |d, k| {
            if d < 2 {
                t.positions()[(d, k)]
            } else {
                0.05 * (k as f64 / 10.0).sin() + t.positions()[(0, k)] * 0.3
            }
        });
        Trajectory::from_positions(t.times().to_vec(), p).unwrap()
    };
    let (demo, out) = (lift(&demo2), lift(&out2));
    let m = LearnedMetric::new(&enc, &demo).unwrap();
    assert!(m.cost(&demo).unwrap() < 1e-3);
    let (l, gp, gv) = m.cost_and_gradient(&out).unwrap();
    assert!((l - m.cost(&out).unwrap()).abs() < 1e-4);
    assert_eq!((gp.nrows(), gv.nrows()), (3, 3));
    let n = out.len();
    let dp = DMatrix::from_fn(3, n, |d, k| ((k as f64 / 20.0) + d as f64).sin());
    let dv = DMatrix::from_fn(3, n, |d, k| ((k as f64 / 15.0) - d as f64).cos());
    assert_directional_derivative(&m, &out, (&gp, &gv), (&dp, &dv));
    assert!(
        m.cost(&out2).is_err(),
        "a 2-D trajectory against a 3-D demo must be rejected"
    );
}

#[test]
fn weights_round_trip_and_mismatches_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("enc.safetensors");
    let enc = Encoder::new(EncoderConfig::letters(), 9).unwrap();
    let meta = metadata(9, 1);
    enc.save(&path, &meta).unwrap();
    let (back, m2) = Encoder::load(&path, 2).unwrap();
    assert_eq!(m2, meta);
    let (demo, out) = adapted();
    let a = LearnedMetric::new(&enc, &demo).unwrap().cost(&out).unwrap();
    let b = LearnedMetric::new(&back, &demo)
        .unwrap()
        .cost(&out)
        .unwrap();
    assert_eq!(a, b);
    // same seed, same weights
    let again = Encoder::new(EncoderConfig::letters(), 9).unwrap();
    assert_eq!(
        LearnedMetric::new(&again, &demo)
            .unwrap()
            .cost(&out)
            .unwrap(),
        a
    );

    let msg = Encoder::load(&path, 3).err().unwrap().to_string();
    assert!(msg.contains("2-D") && msg.contains("3-D"), "{msg}");
    let mut old = meta.clone();
    old.normalisation.resampling = "linear".into();
    write_metadata(&path, &old);
    assert!(
        Encoder::load(&path, 2)
            .err()
            .unwrap()
            .to_string()
            .contains("retrain")
    );
    let mut bad = meta.clone();
    bad.config.embedding = 8;
    write_metadata(&path, &bad);
    assert!(matches!(
        Encoder::load(&path, 2),
        Err(SiameseError::Metadata { .. })
    ));
    // a weights file that is not safetensors names the file
    write_metadata(&path, &meta);
    std::fs::write(&path, b"not a tensor file").unwrap();
    let msg = Encoder::load(&path, 2).err().unwrap().to_string();
    assert!(
        msg.contains("not a safetensors file") && msg.contains("enc.safetensors"),
        "{msg}"
    );
    std::fs::write(siamese::encoder::metadata_path(&path), "{").unwrap();
    assert!(
        Encoder::load(&path, 2)
            .err()
            .unwrap()
            .to_string()
            .contains("not valid encoder metadata")
    );
}

/// KMP meets a desired point far from its reference with a one-sample spike in its positions
/// while its separately predicted velocities stay smooth; the metric must see the spike anyway.
#[test]
fn a_position_spike_counts_even_when_the_velocities_hide_it() {
    let weights = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/models/letters.safetensors");
    let (enc, _) = Encoder::load(&weights, 2).unwrap();
    let demo = letter_demos('G', 1, 3)
        .unwrap()
        .remove(0)
        .resample(400)
        .unwrap();
    let m = LearnedMetric::new(&enc, &demo).unwrap();
    let size = demo.extent();
    let mut spiked = demo.positions().clone();
    let k = demo.len() / 2;
    spiked[(0, k)] += 0.15 * size;
    spiked[(1, k)] -= 0.1 * size;
    // Velocities copied from the demo: they show nothing of the spike.
    let hidden = Trajectory::new(
        demo.times().to_vec(),
        spiked.clone(),
        demo.velocities().clone(),
    )
    .unwrap();
    let honest = Trajectory::from_positions(demo.times().to_vec(), spiked).unwrap();
    let l_hidden = m.cost(&hidden).unwrap();
    assert!((l_hidden - m.cost(&honest).unwrap()).abs() < 1e-6);
    // The failure itself: KMP with a narrow kernel (k_h = 3e4) meets start, via and end with
    // spikes; it must cost more than a smooth adaptation with a wide kernel.
    let demos = letter_demos('G', 5, 0).unwrap();
    let reference = gmr::reference_from_demos(&demos, &GmmConfig::default(), 200).unwrap();
    let mean = &reference.mean;
    let t_via = mean.start_time() + 0.5 * mean.duration();
    let constraints = Constraints {
        start: Some(Waypoint::position(
            mean.start() + dvector![0.15, -0.1] * size,
        )),
        via: vec![ViaPoint {
            t: t_via,
            point: Waypoint::position(mean.sample(t_via).0 + dvector![0.08, 0.05] * size),
        }],
        end: Some(Waypoint::position(
            mean.end() + dvector![-0.1, -0.15] * size,
        )),
    };
    let kmp = Kmp::new(&reference, &constraints, KmpConfig::default()).unwrap();
    let m = LearnedMetric::new(&enc, mean).unwrap();
    let spiky = m
        .cost(&kmp.predict(Theta::new(3e4, 4e-4)).unwrap())
        .unwrap();
    let smooth = m.cost(&kmp.predict(Theta::new(6.0, 1.0)).unwrap()).unwrap();
    assert!(
        spiky > smooth,
        "spiky KMP L = {spiky} should exceed the smooth KMP's L = {smooth}"
    );
}

#[test]
fn an_ensemble_scores_the_root_of_its_members_squared_costs_with_exact_gradients() {
    let members = [5u64, 6, 7].map(|s| Encoder::new(EncoderConfig::letters(), s).unwrap());
    let (demo, out) = adapted();
    let single: Vec<f64> = members
        .iter()
        .map(|e| LearnedMetric::new(e, &demo).unwrap().cost(&out).unwrap())
        .collect();
    let ensemble = Encoder::ensemble(members.to_vec()).unwrap();
    assert_eq!((ensemble.members(), ensemble.embedding_len()), (3, 48));
    let m = LearnedMetric::new(&ensemble, &demo).unwrap();
    let l = m.cost(&out).unwrap();
    let root = single.iter().map(|c| c * c).sum::<f64>().sqrt();
    assert!((l - root).abs() < 1e-4 * root, "{l} vs {root}");
    let (l2, gp, gv) = m.cost_and_gradient(&out).unwrap();
    assert!((l2 - l).abs() < 1e-4);
    let n = out.len();
    let dp = DMatrix::from_fn(2, n, |d, k| ((k as f64 / 20.0) + d as f64).sin());
    let dv = DMatrix::from_fn(2, n, |d, k| ((k as f64 / 15.0) - d as f64).cos());
    assert_directional_derivative(&m, &out, (&gp, &gv), (&dp, &dv));

    // saved and loaded as one file; a file declaring fewer members than it holds is rejected
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ensemble.safetensors");
    let mut meta = metadata(5, 3);
    ensemble.save(&path, &meta).unwrap();
    let (back, _) = Encoder::load(&path, 2).unwrap();
    assert_eq!(
        LearnedMetric::new(&back, &demo)
            .unwrap()
            .cost(&out)
            .unwrap(),
        l
    );
    meta.members = 2;
    assert!(ensemble.save(&path, &meta).is_err());
    write_metadata(&path, &meta);
    let msg = Encoder::load(&path, 2).err().unwrap().to_string();
    assert!(msg.contains("tensors"), "{msg}");
}

/// `p` rotated by `angle`, scaled by `scale` about the origin and shifted.
fn similarity(t: &Trajectory, angle: f64, scale: f64, shift: [f64; 2]) -> Trajectory {
    let (c, s) = (angle.cos() * scale, angle.sin() * scale);
    let p = t.positions();
    let q = DMatrix::from_fn(2, t.len(), |d, k| {
        let (x, y) = (p[(0, k)], p[(1, k)]);
        if d == 0 {
            c * x - s * y + shift[0]
        } else {
            s * x + c * y + shift[1]
        }
    });
    Trajectory::from_positions(t.times().to_vec(), q).unwrap()
}

fn endpoint_aligned(seed: u64) -> Encoder {
    let mut enc = Encoder::new(EncoderConfig::letters(), seed).unwrap();
    enc.frame = FrameKind::EndpointAligned;
    enc
}

#[test]
fn endpoint_aligned_weights_ignore_where_the_adapted_trajectory_is_placed() {
    let enc = endpoint_aligned(5);
    let (demo, out) = adapted();
    let m = LearnedMetric::new(&enc, &demo).unwrap();
    // a similarity-mapped demo is the demo once aligned
    let moved = similarity(&demo, 0.7, 1.8, [4.0, -3.0]);
    assert!(
        m.cost(&moved).unwrap() < 1e-3,
        "{}",
        m.cost(&moved).unwrap()
    );
    // any trajectory scores the same wherever a similarity puts it
    let l = m.cost(&out).unwrap();
    let l2 = m.cost(&similarity(&out, -1.1, 0.6, [-2.0, 5.0])).unwrap();
    assert!((l - l2).abs() < 1e-3 * l.max(1.0), "{l} vs {l2}");
    // the demo frame's encoder sees the move
    let plain = Encoder::new(EncoderConfig::letters(), 5).unwrap();
    let lp = LearnedMetric::new(&plain, &demo).unwrap();
    assert!(lp.cost(&moved).unwrap() > 10.0 * m.cost(&moved).unwrap().max(1e-4));
    // a trajectory whose start and end coincide cannot be placed
    let mut p = out.positions().clone();
    let start = p.column(0).into_owned();
    p.column_mut(out.len() - 1).copy_from(&start);
    let closed = Trajectory::from_positions(out.times().to_vec(), p).unwrap();
    let msg = m.cost(&closed).err().unwrap().to_string();
    assert!(msg.contains("start and end coincide"), "{msg}");
}

#[test]
fn endpoint_aligned_gradient_matches_finite_differences() {
    let enc = endpoint_aligned(6);
    let (demo, out) = adapted();
    let m = LearnedMetric::new(&enc, &demo).unwrap();
    let (l, gp, gv) = m.cost_and_gradient(&out).unwrap();
    assert!((l - m.cost(&out).unwrap()).abs() < 1e-4);
    let n = out.len();
    let dv = DMatrix::zeros(2, n);
    // a smooth perturbation, and one that moves only the endpoints (the alignment's inputs)
    let smooth = DMatrix::from_fn(2, n, |d, k| ((k as f64 / 20.0) + d as f64).sin());
    let ends = DMatrix::from_fn(2, n, |d, k| match (d, k) {
        (0, 0) => 1.0,
        (1, 0) => -0.5,
        (0, k) if k == n - 1 => 0.3,
        (1, k) if k == n - 1 => 0.8,
        _ => 0.0,
    });
    for dp in [&smooth, &ends] {
        assert_directional_derivative(&m, &out, (&gp, &gv), (dp, &dv));
    }
}

#[test]
fn the_frame_is_read_from_the_metadata_and_an_unknown_one_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("enc.safetensors");
    let enc = endpoint_aligned(3);
    let mut meta = metadata(3, 1);
    meta.normalisation = Normalisation::current(FrameKind::EndpointAligned);
    enc.save(&path, &meta).unwrap();
    let (back, _) = Encoder::load(&path, 2).unwrap();
    assert_eq!(back.frame, FrameKind::EndpointAligned);
    let (demo, out) = adapted();
    assert_eq!(
        LearnedMetric::new(&back, &demo)
            .unwrap()
            .cost(&out)
            .unwrap(),
        LearnedMetric::new(&enc, &demo).unwrap().cost(&out).unwrap()
    );
    meta.normalisation.frame = "procrustes".into();
    write_metadata(&path, &meta);
    let msg = Encoder::load(&path, 2).err().unwrap().to_string();
    assert!(
        msg.contains("procrustes") && msg.contains("retrain"),
        "{msg}"
    );
}

/// The letters architecture reading accelerations too.
fn with_accelerations() -> EncoderConfig {
    EncoderConfig {
        accelerations: true,
        ..EncoderConfig::letters()
    }
}

#[test]
fn accelerations_are_a_third_set_of_channels_with_exact_gradients() {
    // x = t^2 over 2 s: the acceleration channel is 2 times its scale wherever the central
    // differences of the central differences are exact (away from the two ends)
    let times: Vec<f64> = (0..201).map(|k| k as f64 * 0.01).collect();
    let positions = DMatrix::from_fn(2, times.len(), |d, k| {
        let t = times[k];
        if d == 0 { t * t } else { 0.5 * t }
    });
    let parabola = Trajectory::from_positions(times, positions).unwrap();
    let frame = siamese::DemoFrame::of(&parabola)
        .unwrap()
        .with_accelerations(Some(siamese::frame::ACCELERATION_WEIGHT));
    assert_eq!(frame.channels_per_dim(), 3);
    let encoded = frame.encode(&parabola, 100).unwrap();
    assert_eq!(encoded.len(), 6 * 100);
    let scale = siamese::frame::ACCELERATION_WEIGHT * frame.duration.powi(2) / frame.scale;
    for k in 2..98 {
        let (ax, ay) = (encoded[4 * 100 + k] as f64, encoded[5 * 100 + k] as f64);
        assert!((ax - 2.0 * scale).abs() < 1e-5 * scale, "k {k}: {ax}");
        assert!(ay.abs() < 1e-6, "k {k}: {ay}");
    }
    // without accelerations the first four channels are the same numbers
    let plain = siamese::DemoFrame::of(&parabola)
        .unwrap()
        .encode(&parabola, 100)
        .unwrap();
    assert_eq!(&encoded[..400], &plain[..]);

    let enc = Encoder::new(with_accelerations(), 5).unwrap();
    let (demo, out) = adapted();
    let m = LearnedMetric::new(&enc, &demo).unwrap();
    assert_eq!(
        m.frame().acceleration_weight,
        Some(siamese::frame::ACCELERATION_WEIGHT)
    );
    let (l, gp, gv) = m.cost_and_gradient(&out).unwrap();
    assert!((l - m.cost(&out).unwrap()).abs() < 1e-4);
    let n = out.len();
    let dp = DMatrix::from_fn(2, n, |d, k| ((k as f64 / 20.0) + d as f64).sin());
    let dv = DMatrix::zeros(2, n);
    assert_directional_derivative(&m, &out, (&gp, &gv), (&dp, &dv));
    // the acceleration channels change the cost: these are not the plain encoder's numbers
    let plain = Encoder::new(EncoderConfig::letters(), 5).unwrap();
    let lp = LearnedMetric::new(&plain, &demo)
        .unwrap()
        .cost(&out)
        .unwrap();
    assert_ne!(l, lp);
}

#[test]
fn acceleration_weights_round_trip_and_must_declare_their_weight() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("acc.safetensors");
    let enc = Encoder::new(with_accelerations(), 4).unwrap();
    let mut meta = metadata(4, 1);
    meta.config = with_accelerations();
    meta.normalisation = Normalisation::current(FrameKind::Demo)
        .with_accelerations(Some(siamese::frame::ACCELERATION_WEIGHT));
    enc.save(&path, &meta).unwrap();
    let (back, m2) = Encoder::load(&path, 2).unwrap();
    assert_eq!(m2, meta);
    assert!(back.config.accelerations);
    assert_eq!(back.acceleration_weight, enc.acceleration_weight);
    let (demo, out) = adapted();
    assert_eq!(
        LearnedMetric::new(&back, &demo)
            .unwrap()
            .cost(&out)
            .unwrap(),
        LearnedMetric::new(&enc, &demo).unwrap().cost(&out).unwrap()
    );
    // the plain letters metadata leaves both fields out of the JSON
    let plain = serde_json::to_string(&metadata(4, 1)).unwrap();
    assert!(!plain.contains("acceleration"), "{plain}");

    let mut undeclared = meta.clone();
    undeclared.normalisation.acceleration_weight = None;
    write_metadata(&path, &undeclared);
    let msg = Encoder::load(&path, 2).err().unwrap().to_string();
    assert!(msg.contains("acceleration"), "{msg}");
    let mut negative = meta.clone();
    negative.normalisation.acceleration_weight = Some(-0.5);
    write_metadata(&path, &negative);
    let msg = Encoder::load(&path, 2).err().unwrap().to_string();
    assert!(msg.contains("positive weight"), "{msg}");
    // another declared weight is read and used: the same network scores differently
    let mut other = meta.clone();
    other.normalisation.acceleration_weight = Some(0.003);
    write_metadata(&path, &other);
    let (light, _) = Encoder::load(&path, 2).unwrap();
    assert_eq!(light.acceleration_weight, Some(0.003));
    assert_ne!(
        LearnedMetric::new(&light, &demo)
            .unwrap()
            .cost(&out)
            .unwrap(),
        LearnedMetric::new(&enc, &demo).unwrap().cost(&out).unwrap()
    );
}
