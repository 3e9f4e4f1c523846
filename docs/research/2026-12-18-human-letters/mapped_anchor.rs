use harness::cross_validation::{demo_set, letter_folds};
use harness::experiments::{dmp_case, kmp_case, sweep_grid, verdict};
use harness::letter_training::read_letter_folder;
use harness::stats::spearman;
use lfd_core::metrics;
use siamese::{Encoder, LearnedMetric};

//! The learned metric and MSE against the reference mapped onto a draw's start and end (the
//! similarity map), beside the same against the reference, over the cross-validated human
//! letters: mean Spearman with the judge per primitive.
//!
//! Run: copy into `examples/`, add it as an `[[example]]` of `tests/Cargo.toml`, then
//! `cargo run --release -p autolfd-tests --example mapped_anchor -- LETTERS_DIR FOLDS_DIR`
//! where FOLDS_DIR holds the seed-0 fold weights of `experiments metric --human` (3 folds).

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::Path::new(&args[1]);
    let folds_dir = std::path::Path::new(&args[2]);
    let rec = read_letter_folder(dir).unwrap();
    let letters: Vec<char> = rec.keys().copied().collect();
    let folds = letter_folds(&letters, 3).unwrap();
    let mut acc: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for (f, held) in folds.iter().enumerate() {
        let name: String = held.iter().collect();
        let weights = folds_dir.join(format!("fold{f}-of3-seed0-{name}.safetensors"));
        let (enc, _) = Encoder::load(&weights, 2).unwrap();
        for c in held {
            let set = demo_set(*c, &rec[c]);
            for seed in 0..10 {
                for prim in ["dmp", "kmp"] {
                    let case = if prim == "dmp" {
                        match dmp_case(&set, seed, lfd_core::ForcingScaling::Similarity) {
                            Ok(c) => c,
                            Err(_) => continue,
                        }
                    } else {
                        kmp_case(&set, seed).unwrap()
                    };
                    let Some(mapped) = case.shape_preserving().unwrap() else { continue };
                    let l_ref = LearnedMetric::new(&enc, &case.reference).unwrap();
                    let l_map = LearnedMetric::new(&enc, &mapped).unwrap();
                    let mut cols: [Vec<f64>; 5] = Default::default();
                    for theta in sweep_grid(prim == "kmp") {
                        let t = case.adapt(theta).unwrap();
                        cols[0].push(verdict(&case, &t).unwrap().judge.total);
                        cols[1].push(l_ref.cost(&t).unwrap());
                        cols[2].push(l_map.cost(&t).unwrap());
                        cols[3].push(metrics::mse(&t, &case.reference).unwrap());
                        cols[4].push(metrics::mse(&t, &mapped).unwrap());
                    }
                    for (k, name) in [(1, "learned"), (2, "learned_mapped"), (3, "mse"), (4, "mse_mapped")] {
                        acc.entry(format!("{prim} {name}")).or_default().push(spearman(&cols[k], &cols[0]));
                    }
                }
            }
        }
    }
    for (k, v) in &acc {
        let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        println!("{k}: mean Spearman {:.3} over {}", v.iter().sum::<f64>() / v.len() as f64, v.len());
    }
}
