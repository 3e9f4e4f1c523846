//! The plain-Rust network against an independent implementation — candle 0.11's conv1d, linear
//! layers and autograd, run by `peers` on the same seeded weights and committed as a fixture —
//! for embeddings, the input gradient the learned metric uses and the triplet loss's bias and
//! dense gradients; and every parameter's gradient against finite differences.

use serde::Deserialize;
use siamese::network::to_file_layout;
use siamese::train::{TripletLoss, loss_and_gradients};
use siamese::{Encoder, EncoderConfig, Triplet};

/// How to rewrite the fixture when the network or its initialisation changes on purpose.
const REGENERATE: &str = "cargo run --manifest-path peers/Cargo.toml --bin candle_reference";

#[derive(Deserialize)]
struct Embeddings {
    dim: usize,
    seed: u64,
    parameter_checksum: [f64; 2],
    inputs: Vec<Vec<f32>>,
    embeddings: Vec<f32>,
    target: Vec<f32>,
    distance: f32,
    input_gradient: Vec<f32>,
}

#[derive(Deserialize)]
struct Gradient {
    name: String,
    len: usize,
    indices: Vec<usize>,
    values: Vec<f32>,
    abs_sum: f64,
}

#[derive(Deserialize)]
struct TripletLossReference {
    seed: u64,
    parameter_checksum: [f64; 2],
    margin: f64,
    triplets: Vec<[Vec<f32>; 3]>,
    loss: f32,
    gradients: Vec<Gradient>,
}

#[derive(Deserialize)]
struct Fixture {
    embeddings: Vec<Embeddings>,
    triplet_loss: TripletLossReference,
}

fn fixture() -> Fixture {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/candle-reference.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}; write it with `{REGENERATE}`", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The seeded encoder a fixture entry was computed on, refused when its weights differ.
fn encoder(config: EncoderConfig, seed: u64, checksum: [f64; 2]) -> Encoder {
    let enc = Encoder::new(config, seed).unwrap();
    let own = enc
        .named_parameters()
        .iter()
        .flat_map(|(_, _, v)| v.iter().map(|&x| x as f64))
        .fold([0.0, 0.0], |[s, a], x| [s + x, a + x.abs()]);
    assert!(
        (own[0] - checksum[0]).abs() <= 1e-9 * checksum[1]
            && (own[1] - checksum[1]).abs() <= 1e-9 * checksum[1],
        "the encoder's seeded initialisation no longer matches the candle fixture \
         ({own:?} against {checksum:?}); if that change is intended, run `{REGENERATE}`"
    );
    enc
}

fn input(enc: &Encoder, phase: f32) -> Vec<f32> {
    (0..enc.geometry().input_len())
        .map(|k| ((k as f32) * 0.37 + phase).sin() * (1.0 + 0.3 * phase))
        .collect()
}

fn assert_close(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = a.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-3);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-4 * scale,
            "{what}[{k}]: {x} vs {y} (scale {scale})"
        );
    }
}

#[test]
fn embeddings_and_input_gradient_match_candle() {
    let fixture = fixture();
    assert_eq!(fixture.embeddings.len(), 2, "a 2-D and a 3-D encoder");
    for case in &fixture.embeddings {
        let config = EncoderConfig {
            dim: case.dim,
            ..EncoderConfig::letters()
        };
        let enc = encoder(config.clone(), case.seed, case.parameter_checksum);
        let refs: Vec<&[f32]> = case.inputs.iter().map(|v| v.as_slice()).collect();
        assert_close(
            &case.embeddings,
            &enc.embed_batch(&refs).unwrap(),
            "batch embedding",
        );
        assert_close(
            &case.embeddings[..config.embedding],
            &enc.embed(&case.inputs[0]).unwrap(),
            "single embedding",
        );
        let (d, g_plain) = enc
            .distance_and_gradient(&case.inputs[0], &case.target)
            .unwrap();
        assert!(
            (d - case.distance).abs() < 1e-4 * d.max(1.0),
            "{d} vs {}",
            case.distance
        );
        assert_close(&case.input_gradient, &g_plain, "input gradient");
    }
}

fn test_triplets(enc: &Encoder) -> Vec<Triplet> {
    (0..5)
        .map(|k| {
            let k = k as f32;
            Triplet {
                anchor: input(enc, k),
                // the positive far, the negative near: every triplet violates the margin
                positive: input(enc, k + 1.7),
                negative: input(enc, k + 0.05),
                positive_kind: siamese::triplets::PositiveKind::Given,
                negative_kind: siamese::triplets::NegativeKind::Given,
                letter: 'A',
            }
        })
        .collect()
}

/// Every parameter's gradient against central differences of the loss (sampled entries). candle
/// 0.11's autograd is no reference for the convolution weights: with stride 2 and padding 2 its
/// kernel gradients disagree with finite differences (conv1.weight[0]: -0.070 against -0.009),
/// while its bias and dense gradients agree with ours to 1e-6.
#[test]
fn every_parameter_gradient_matches_finite_differences() {
    let enc = Encoder::new(EncoderConfig::letters(), 4).unwrap();
    let triplets = test_triplets(&enc);
    let refs: Vec<&Triplet> = triplets.iter().collect();
    gradients_match_finite_differences(&enc, &refs, TripletLoss::PAPER);
}

/// With a positive pull, also on triplets that already meet the margin (where only the pull
/// acts): the gradient again against central differences.
#[test]
fn positive_pull_gradient_matches_finite_differences() {
    let enc = Encoder::new(EncoderConfig::letters(), 4).unwrap();
    let mut triplets = test_triplets(&enc);
    for t in triplets.iter_mut().step_by(2) {
        std::mem::swap(&mut t.positive, &mut t.negative);
    }
    let refs: Vec<&Triplet> = triplets.iter().collect();
    let pull = TripletLoss {
        margin: 0.5,
        positive_pull: 0.3,
    };
    let (with_pull, _) = loss_and_gradients(&enc, &refs, pull).unwrap();
    let (without, _) = loss_and_gradients(&enc, &refs, TripletLoss::PAPER).unwrap();
    assert!(with_pull > without, "the pull adds to the loss");
    gradients_match_finite_differences(&enc, &refs, pull);
    // the milder distortion of a graded triplet is not a good adaptation: never pulled in
    let graded: Vec<Triplet> = triplets
        .iter()
        .cloned()
        .map(|t| Triplet {
            positive_kind: siamese::triplets::PositiveKind::GradedMilder,
            ..t
        })
        .collect();
    let graded: Vec<&Triplet> = graded.iter().collect();
    let (graded_pull, _) = loss_and_gradients(&enc, &graded, pull).unwrap();
    let (graded_plain, _) = loss_and_gradients(&enc, &graded, TripletLoss::PAPER).unwrap();
    assert_eq!(graded_pull, graded_plain);
}

fn gradients_match_finite_differences(enc: &Encoder, refs: &[&Triplet], triplet_loss: TripletLoss) {
    let loss = |e: &Encoder| loss_and_gradients(e, refs, triplet_loss).unwrap().0;
    let (_, grads) = loss_and_gradients(enc, refs, triplet_loss).unwrap();
    for (p, g) in grads.iter().enumerate() {
        let scale = g.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        for j in 0..8 {
            let i = (j * 7919 + 13) % g.len();
            let h = 1e-2f32;
            let mut plus = enc.clone();
            plus.parameters_mut()[p][i] += h;
            let mut minus = enc.clone();
            minus.parameters_mut()[p][i] -= h;
            let fd = (loss(&plus) - loss(&minus)) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() <= 0.05 * g[i].abs() + 0.01 * scale + 1e-5,
                "{}[{i}]: finite difference {fd}, analytic {}",
                enc.named_parameters()[p].0,
                g[i]
            );
        }
    }
}

#[test]
fn bias_and_dense_gradients_match_candle_autograd() {
    let reference = fixture().triplet_loss;
    let enc = encoder(
        EncoderConfig::letters(),
        reference.seed,
        reference.parameter_checksum,
    );
    let triplets: Vec<Triplet> = reference
        .triplets
        .iter()
        .map(|[anchor, positive, negative]| Triplet {
            anchor: anchor.clone(),
            positive: positive.clone(),
            negative: negative.clone(),
            positive_kind: siamese::triplets::PositiveKind::Given,
            negative_kind: siamese::triplets::NegativeKind::Given,
            letter: 'A',
        })
        .collect();
    let refs: Vec<&Triplet> = triplets.iter().collect();
    let (loss, grads) = loss_and_gradients(
        &enc,
        &refs,
        TripletLoss {
            margin: reference.margin,
            positive_pull: 0.0,
        },
    )
    .unwrap();
    assert!((loss - reference.loss).abs() < 1e-4 * reference.loss.max(1.0));
    let named = enc.named_parameters();
    let mut compared = 0;
    for expected in &reference.gradients {
        let index = named
            .iter()
            .position(|(name, _, _)| *name == expected.name)
            .unwrap_or_else(|| panic!("no parameter {} (run `{REGENERATE}`)", expected.name));
        let g = to_file_layout(enc.geometry(), index, &grads[index]);
        assert_eq!(g.len(), expected.len, "{}: length", expected.name);
        let sampled: Vec<f32> = expected.indices.iter().map(|&i| g[i]).collect();
        assert_close(&expected.values, &sampled, &expected.name);
        // the whole gradient, sampled or not, to the entries' own tolerance (1e-4 of the
        // larger of the sum and a 1e-3 floor per entry)
        let abs_sum: f64 = g.iter().map(|&v| v.abs() as f64).sum();
        let floor = 1e-3 * expected.len as f64;
        assert!(
            (abs_sum - expected.abs_sum).abs() <= 1e-4 * expected.abs_sum.max(floor),
            "{}: sum of |gradient| {abs_sum} against candle's {}",
            expected.name,
            expected.abs_sum
        );
        compared += 1;
    }
    // every bias and both dense layers' weights
    assert_eq!(compared, named.len() - 3);
}
