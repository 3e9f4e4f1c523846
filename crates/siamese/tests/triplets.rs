//! Triplet generation: seeded, sized, labelled by provenance.

use siamese::triplets::{TripletConfig, generate};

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
        .filter(|t| t.negative_kind == "graded_dmp")
        .collect();
    // most graded draws find two Thetas whose reproduction errors differ enough
    assert!(pairs.len() > 100, "{} graded DMP pairs", pairs.len());
    assert!(pairs.iter().all(|t| t.positive_kind == "dmp_milder"));
    assert!(pairs.iter().all(|t| t.positive != t.negative));
}
