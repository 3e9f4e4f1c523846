//! The plain-Rust network against an independent implementation (candle's conv1d, linear and
//! autograd) on the same weights: embeddings, the input gradient the learned metric uses, and
//! every parameter's gradient of the triplet loss that training uses.

use candle_core::{D, DType, Device, Module, Tensor, Var};
use candle_nn::{Conv1dConfig, VarBuilder, VarMap};
use siamese::network::to_file_layout;
use siamese::train::{TripletLoss, loss_and_gradients};
use siamese::{Encoder, EncoderConfig, Triplet};

/// candle's version of the encoder, with its variables set to `enc`'s parameters.
struct Reference {
    varmap: VarMap,
    convs: Vec<candle_nn::Conv1d>,
    fc1: candle_nn::Linear,
    fc2: candle_nn::Linear,
}

impl Reference {
    fn of(enc: &Encoder) -> Self {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let cfg = Conv1dConfig {
            padding: 2,
            stride: 2,
            ..Default::default()
        };
        let c = enc.config.channels;
        let inputs = [2 * enc.config.dim, c[0], c[1]];
        let convs = (0..3)
            .map(|k| {
                candle_nn::conv1d(inputs[k], c[k], 5, cfg, vb.pp(format!("conv{}", k + 1))).unwrap()
            })
            .collect();
        let flat = enc.geometry().flat();
        let fc1 = candle_nn::linear(flat, enc.config.hidden, vb.pp("fc1")).unwrap();
        let fc2 = candle_nn::linear(enc.config.hidden, enc.config.embedding, vb.pp("fc2")).unwrap();
        {
            let data = varmap.data().lock().unwrap();
            for (name, shape, values) in enc.named_parameters() {
                let t = Tensor::from_vec(values, shape, &Device::Cpu).unwrap();
                data[name.as_str()].set(&t).unwrap();
            }
        }
        Reference {
            varmap,
            convs,
            fc1,
            fc2,
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = x.clone();
        for c in &self.convs {
            h = c.forward(&h).unwrap().silu().unwrap();
        }
        let h = h.flatten_from(1).unwrap();
        let h = self.fc1.forward(&h).unwrap().silu().unwrap();
        self.fc2.forward(&h).unwrap()
    }

    fn var(&self, name: &str) -> Var {
        self.varmap.data().lock().unwrap()[name].clone()
    }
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
    for dim in [2, 3] {
        let config = EncoderConfig {
            dim,
            ..EncoderConfig::letters()
        };
        let enc = Encoder::new(config.clone(), 11).unwrap();
        let reference = Reference::of(&enc);
        let inputs: Vec<Vec<f32>> = (0..3).map(|k| input(&enc, k as f32)).collect();
        let refs: Vec<&[f32]> = inputs.iter().map(|v| v.as_slice()).collect();
        let x =
            Tensor::from_vec(inputs.concat(), (3, 2 * dim, config.n_points), &Device::Cpu).unwrap();
        let expected = reference
            .forward(&x)
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_close(
            &expected,
            &enc.embed_batch(&refs).unwrap(),
            "batch embedding",
        );
        assert_close(
            &expected[..config.embedding],
            &enc.embed(&inputs[0]).unwrap(),
            "single embedding",
        );

        let target: Vec<f32> = (0..config.embedding)
            .map(|k| (k as f32 * 0.1).cos())
            .collect();
        let xv = Var::from_tensor(&x.narrow(0, 0, 1).unwrap()).unwrap();
        let t = Tensor::from_vec(target.clone(), (1, config.embedding), &Device::Cpu).unwrap();
        let l = ((reference.forward(xv.as_tensor()) - t)
            .unwrap()
            .sqr()
            .unwrap()
            .sum(D::Minus1)
            .unwrap()
            + 1e-12)
            .unwrap()
            .sqrt()
            .unwrap()
            .sum_all()
            .unwrap();
        let grads = l.backward().unwrap();
        let g = grads
            .get(xv.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let (d, g_plain) = enc.distance_and_gradient(&inputs[0], &target).unwrap();
        assert!((d - l.to_scalar::<f32>().unwrap()).abs() < 1e-4 * d.max(1.0));
        assert_close(&g, &g_plain, "input gradient");
    }
}

/// The mean triplet loss in candle, on candle's copy of the weights.
fn candle_loss(enc: &Encoder, reference: &Reference, triplets: &[Triplet], margin: f64) -> Tensor {
    let n = enc.config.n_points;
    let c = 2 * enc.config.dim;
    let stacked: Vec<f32> = triplets
        .iter()
        .map(|t| t.anchor.clone())
        .chain(triplets.iter().map(|t| t.positive.clone()))
        .chain(triplets.iter().map(|t| t.negative.clone()))
        .collect::<Vec<_>>()
        .concat();
    let b = triplets.len();
    let x = Tensor::from_vec(stacked, (3 * b, c, n), &Device::Cpu).unwrap();
    let e = reference.forward(&x);
    let dist = |u: &Tensor, v: &Tensor| {
        ((u - v).unwrap().sqr().unwrap().sum(D::Minus1).unwrap() + 1e-9)
            .unwrap()
            .sqrt()
            .unwrap()
    };
    let (a, p, q) = (
        e.narrow(0, 0, b).unwrap(),
        e.narrow(0, b, b).unwrap(),
        e.narrow(0, 2 * b, b).unwrap(),
    );
    ((dist(&a, &p) - dist(&a, &q)).unwrap() + margin)
        .unwrap()
        .relu()
        .unwrap()
        .mean_all()
        .unwrap()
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

/// Every parameter's gradient against central differences of the loss (sampled entries).
/// candle 0.11's autograd is no reference for the convolution weights: with stride 2 and padding
/// 2 its kernel gradients disagree with finite differences (conv1.weight[0]: -0.070 against
/// -0.009), while its bias and dense gradients agree with ours to 1e-6.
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
    let enc = Encoder::new(EncoderConfig::letters(), 4).unwrap();
    let reference = Reference::of(&enc);
    let triplets = test_triplets(&enc);
    let refs: Vec<&Triplet> = triplets.iter().collect();
    let margin = 0.5;
    let (loss, grads) = loss_and_gradients(
        &enc,
        &refs,
        TripletLoss {
            margin,
            positive_pull: 0.0,
        },
    )
    .unwrap();
    let expected_loss = candle_loss(&enc, &reference, &triplets, margin);
    let store = expected_loss.backward().unwrap();
    let expected_loss = expected_loss.to_scalar::<f32>().unwrap();
    assert!((loss - expected_loss).abs() < 1e-4 * expected_loss.max(1.0));
    for (index, ((name, _, _), g)) in enc.named_parameters().iter().zip(&grads).enumerate() {
        if name.starts_with("conv") && name.ends_with("weight") {
            continue;
        }
        let g = to_file_layout(enc.geometry(), index, g);
        let var = reference.var(name);
        let expected = store
            .get(var.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_close(&expected, &g, name);
    }
}
