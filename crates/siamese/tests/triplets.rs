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
    ] {
        assert!(
            kinds.iter().any(|x| x == k),
            "no {k} negatives in {kinds:?}"
        );
    }
    assert!(kinds.iter().any(|k| k.starts_with("graded_")));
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
