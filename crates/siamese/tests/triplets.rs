//! Triplet generation: seeded, sized, labelled by provenance.

use siamese::triplets::{Failure, NegativeKind, PositiveKind, TripletConfig, generate};

#[test]
fn generation_is_seeded_and_covers_every_negative_kind() {
    let letters = ['B', 'C', 'S'];
    let cfg = TripletConfig::letters(&letters, 600, 4);
    let a = generate(&cfg, &letters).unwrap();
    let b = generate(&cfg, &letters).unwrap();
    assert_eq!(a.hash(), b.hash());
    assert_eq!(a.triplets.len(), 600);
    assert_eq!(a.triplets[0].anchor.len(), 2 * 2 * 100);
    let kinds: Vec<String> = a.negative_kinds().into_iter().map(|(k, _)| k).collect();
    for k in [
        "other_letter",
        "abrupt_end",
        "abrupt_start",
        "narrow_via",
        "flattened",
        "loop",
        "kink",
        "jitter",
        "stretched",
        "squashed",
        "oversmoothed",
        "spiked_points",
        "dmp_shape_lost",
    ] {
        assert!(
            kinds.iter().any(|x| x == k),
            "no {k} negatives in {kinds:?}"
        );
    }
    assert!(kinds.iter().any(|k| k.starts_with("graded_")));
    assert!(
        !kinds.iter().any(|k| k == "graded_dmp"),
        "graded DMP pairs are off in the default recipe"
    );
    let other = generate(&TripletConfig::letters(&letters, 600, 5), &letters).unwrap();
    assert_ne!(a.hash(), other.hash());
    assert!(a.triplets.iter().all(|t| {
        t.anchor
            .iter()
            .chain(&t.positive)
            .chain(&t.negative)
            .all(|v| v.is_finite())
    }));
}

#[test]
fn graded_dmp_pairs_appear_when_asked_for_and_stay_seeded() {
    let letters = ['B', 'C', 'S'];
    let mut cfg = TripletConfig::letters(&letters, 400, 7);
    cfg.graded_fraction = 0.5;
    cfg.dmp_graded_fraction = 1.0;
    let a = generate(&cfg, &letters).unwrap();
    let b = generate(&cfg, &letters).unwrap();
    assert_eq!(a.hash(), b.hash());
    let pairs: Vec<_> = a
        .triplets
        .iter()
        .filter(|t| t.negative_kind == NegativeKind::GradedDmp)
        .collect();
    // most graded draws find two Thetas whose reproduction errors differ enough
    assert!(pairs.len() > 100, "{} graded DMP pairs", pairs.len());
    assert!(
        pairs
            .iter()
            .all(|t| t.positive_kind == PositiveKind::DmpMilder)
    );
    assert!(pairs.iter().all(|t| t.positive != t.negative));
}

#[test]
fn graded_blends_appear_when_asked_for_and_order_their_two_weights() {
    let letters = ['B', 'C', 'S'];
    let plain = TripletConfig::letters(&letters, 400, 7);
    let mut cfg = plain.clone();
    cfg.graded_fraction = 0.5;
    cfg.blend_graded_fraction = 1.0;
    let a = generate(&cfg, &letters).unwrap();
    assert_eq!(a.hash(), generate(&cfg, &letters).unwrap().hash());
    let blends: Vec<_> = a
        .triplets
        .iter()
        .filter(|t| matches!(t.negative_kind, NegativeKind::Blend(_)))
        .collect();
    assert!(blends.len() > 150, "{} graded blends", blends.len());
    assert!(
        blends
            .iter()
            .all(|t| t.positive_kind == PositiveKind::GradedMilder)
    );
    assert!(blends.iter().all(|t| !t.positive_preserves_shape()));
    // the milder blend is nearer the demo than the stronger one in the encoder's input in most
    // triplets, not all: both are blends of the *mapped* demo, which moved endpoints already
    // take away from the demo (87 % here)
    let dist = |x: &[f32], y: &[f32]| -> f64 {
        x.iter()
            .zip(y)
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let nearer = blends
        .iter()
        .filter(|t| dist(&t.anchor, &t.positive) < dist(&t.anchor, &t.negative))
        .count();
    assert!(
        nearer * 4 >= blends.len() * 3,
        "{nearer} of {}",
        blends.len()
    );
    assert_ne!(a.hash(), generate(&plain, &letters).unwrap().hash());
}

/// The DMP negatives' forcing scaling changes those negatives and nothing else: their labels
/// come from the DMP's reproduction of its own demo, the same under either scaling, so the
/// random stream and every other triplet stay as they were.
#[test]
fn similarity_scaled_dmp_negatives_change_only_the_dmp_negatives() {
    let letters = ['B', 'C', 'S'];
    let plain = TripletConfig::letters(&letters, 300, 11);
    let mut cfg = plain.clone();
    cfg.dmp_scaling = lfd_core::ForcingScaling::Similarity;
    let (a, b) = (
        generate(&plain, &letters).unwrap(),
        generate(&cfg, &letters).unwrap(),
    );
    let mut changed = 0;
    for (x, y) in a.triplets.iter().zip(&b.triplets) {
        assert_eq!(x.negative_kind, y.negative_kind);
        assert_eq!((&x.anchor, &x.positive), (&y.anchor, &y.positive));
        if x.negative_kind == NegativeKind::Plain(Failure::DmpShapeLost) {
            changed += (x.negative != y.negative) as usize;
        } else {
            assert_eq!(x.negative, y.negative, "{}", x.negative_kind);
        }
    }
    assert!(changed > 0, "no DMP negative changed");
}

#[test]
fn gmr_reference_anchors_are_seeded_and_smoother_than_single_demos() {
    let letters = ['B', 'C', 'S'];
    let plain = TripletConfig::letters(&letters, 200, 9);
    let mut cfg = plain.clone();
    cfg.gmr_anchor_fraction = 1.0;
    let a = generate(&cfg, &letters).unwrap();
    assert_eq!(a.hash(), generate(&cfg, &letters).unwrap().hash());
    let single = generate(&plain, &letters).unwrap();
    assert_ne!(a.hash(), single.hash());
    // A GMR mean averages five demos' wobble away: its encoded accelerations (second
    // differences of the velocity rows) are smaller than a single demo's.
    let roughness = |set: &siamese::TripletSet| -> f64 {
        let n = set.n_points;
        let mut sum = 0.0;
        for t in &set.triplets {
            for row in 2..4 {
                let v = &t.anchor[row * n..(row + 1) * n];
                sum += v
                    .windows(3)
                    .map(|w| f64::from(w[0] - 2.0 * w[1] + w[2]).powi(2))
                    .sum::<f64>();
            }
        }
        sum / set.triplets.len() as f64
    };
    let (r_mean, r_single) = (roughness(&a), roughness(&single));
    assert!(
        r_mean < r_single,
        "GMR anchors {r_mean:.4} vs single demos {r_single:.4}"
    );
}

#[test]
fn endpoint_warps_and_shrunk_negatives_appear_when_asked_for() {
    let letters = ['B', 'C', 'S'];
    let mut cfg = TripletConfig::letters(&letters, 300, 11);
    cfg.endpoint_warp_fraction = 0.5;
    cfg.shrunk_fraction = 0.5;
    let a = generate(&cfg, &letters).unwrap();
    assert_eq!(a.hash(), generate(&cfg, &letters).unwrap().hash());
    let warps = a
        .triplets
        .iter()
        .filter(|t| t.positive_kind == PositiveKind::EndpointWarp)
        .count();
    let shrunk = a
        .triplets
        .iter()
        .filter(|t| t.negative_kind == NegativeKind::Plain(Failure::Shrunk))
        .count();
    // about half of the ~225 plain triplets each; a shrunk draw can be refused and redrawn
    assert!((60..170).contains(&warps), "{warps} endpoint warps");
    assert!((40..170).contains(&shrunk), "{shrunk} shrunk negatives");
    let plain = generate(&TripletConfig::letters(&letters, 300, 11), &letters).unwrap();
    assert!(
        plain
            .triplets
            .iter()
            .all(|t| t.positive_kind != PositiveKind::EndpointWarp
                && t.negative_kind != NegativeKind::Plain(Failure::Shrunk))
    );
}

#[test]
fn kmp_shape_lost_negatives_appear_when_asked_for() {
    let letters = ['B', 'C', 'S'];
    let plain = TripletConfig::letters(&letters, 200, 13);
    let mut cfg = plain.clone();
    cfg.kmp_lost_fraction = 0.5;
    let a = generate(&cfg, &letters).unwrap();
    assert_eq!(a.hash(), generate(&cfg, &letters).unwrap().hash());
    let lost: Vec<_> = a
        .triplets
        .iter()
        .filter(|t| t.negative_kind == NegativeKind::Plain(Failure::KmpShapeLost))
        .collect();
    // about half of the ~150 plain triplets; a draw with no lost Theta falls back
    assert!(
        (30..120).contains(&lost.len()),
        "{} KMP negatives",
        lost.len()
    );
    assert!(lost.iter().all(|t| t.negative != t.positive));
    let without = generate(&plain, &letters).unwrap();
    assert!(
        without
            .triplets
            .iter()
            .all(|t| t.negative_kind != NegativeKind::Plain(Failure::KmpShapeLost))
    );
}

#[test]
fn kmp_collapse_negatives_appear_when_asked_for() {
    let letters = ['B', 'C', 'S'];
    let plain = TripletConfig::letters(&letters, 200, 13);
    let mut cfg = plain.clone();
    cfg.kmp_collapse_fraction = 0.5;
    let a = generate(&cfg, &letters).unwrap();
    assert_eq!(a.hash(), generate(&cfg, &letters).unwrap().hash());
    let collapsed: Vec<_> = a
        .triplets
        .iter()
        .filter(|t| t.negative_kind == NegativeKind::Plain(Failure::KmpCollapse))
        .collect();
    // about half of the ~150 plain triplets
    assert!(
        (40..110).contains(&collapsed.len()),
        "{} collapse negatives",
        collapsed.len()
    );
    assert!(collapsed.iter().all(|t| t.negative != t.positive));
    let without = generate(&plain, &letters).unwrap();
    assert!(
        without
            .triplets
            .iter()
            .all(|t| t.negative_kind != NegativeKind::Plain(Failure::KmpCollapse))
    );
}
