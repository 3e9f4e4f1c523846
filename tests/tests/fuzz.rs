//! The fuzz corpus: arbitrary bytes, and mutations of a valid file of each format (flipped
//! bytes, truncations, repeated slices), fed to every loader a user's file reaches — CSV, NPY
//! and MAT demonstrations, scenario TOML, URDF, encoder weights with their metadata. Each must
//! return `Ok` or a typed error: never panic, abort or hang. The valid seeds are the
//! repository's own files and files the project writes; `tests/fuzz-corpus/` holds hostile
//! cases found by hand, each run as it is.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use sim::ScenarioFile as _;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// One edit of a seed file.
#[derive(Clone, Debug)]
enum Edit {
    /// Overwrite the byte at this fraction of the length.
    Set(f64, u8),
    /// Cut the file at this fraction.
    Truncate(f64),
    /// Repeat the slice between two fractions after itself.
    Repeat(f64, f64),
    /// Insert bytes at this fraction.
    Insert(f64, Vec<u8>),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (0.0..1.0, any::<u8>()).prop_map(|(at, b)| Edit::Set(at, b)),
        1 => (0.0..1.0).prop_map(Edit::Truncate),
        1 => (0.0..1.0, 0.0..0.2).prop_map(|(a, len)| Edit::Repeat(a, len)),
        2 => (0.0..1.0, proptest::collection::vec(any::<u8>(), 1..9))
            .prop_map(|(at, bytes)| Edit::Insert(at, bytes)),
    ]
}

fn mutate(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut bytes = seed.to_vec();
    let at = |f: f64, len: usize| ((f * len as f64) as usize).min(len);
    for e in edits {
        let len = bytes.len();
        match e {
            Edit::Set(f, b) if len > 0 => {
                let i = at(*f, len - 1);
                bytes[i] = *b;
            }
            Edit::Set(..) => {}
            Edit::Truncate(f) => bytes.truncate(at(*f, len)),
            Edit::Repeat(f, l) => {
                let start = at(*f, len);
                let end = (start + at(*l, len)).min(len);
                let slice = bytes[start..end].to_vec();
                bytes.splice(end..end, slice);
            }
            Edit::Insert(f, more) => {
                let i = at(*f, len);
                bytes.splice(i..i, more.iter().copied());
            }
        }
    }
    bytes
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    proptest::collection::vec(edit(), 1..6)
}

fn demos() -> Vec<lfd_core::Trajectory> {
    lfd_core::letters::letter_demos('G', 2, 3).expect("built-in letters")
}

/// A loaded demonstration set must be usable: positions and times finite.
fn check_demos(result: lfd_core::Result<Vec<lfd_core::Trajectory>>) {
    if let Ok(demos) = result {
        for d in demos {
            assert!(d.positions().iter().all(|v| v.is_finite()));
            assert!(d.times().iter().all(|v| v.is_finite()));
        }
    }
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 1000,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn demonstration_loaders_never_panic_on_arbitrary_bytes(
        bytes in proptest::collection::vec(any::<u8>(), 0..600)
    ) {
        let path = Path::new("fuzz");
        check_demos(lfd_core::io::csv::parse(&bytes, path));
        check_demos(lfd_core::io::npy::parse(&bytes, path));
        check_demos(lfd_core::io::mat::parse_demos(&bytes, path));
    }

    #[test]
    fn csv_loader_never_panics_on_mutated_files(edits in edits()) {
        let seed = lfd_core::io::csv::to_string(&demos());
        let bytes = mutate(seed.as_bytes(), &edits);
        check_demos(lfd_core::io::csv::parse(&bytes, Path::new("fuzz.csv")));
    }

    #[test]
    fn npy_loader_never_panics_on_mutated_files(edits in edits()) {
        let seed = lfd_core::io::npy::to_bytes(&demos()).expect("write npy");
        let bytes = mutate(&seed, &edits);
        check_demos(lfd_core::io::npy::parse(&bytes, Path::new("fuzz.npy")));
    }

    #[test]
    fn mat_loader_never_panics_on_mutated_files(edits in edits()) {
        let seed = lfd_core::io::mat::to_bytes(&demos());
        let bytes = mutate(&seed, &edits);
        check_demos(lfd_core::io::mat::parse_demos(&bytes, Path::new("fuzz.mat")));
    }
}

/// Writes `bytes` as `name` in a fresh folder beside copies of what scenario files point at.
fn scratch(name: &str, bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).expect("write");
    (dir, path)
}

/// A scenario's text with its URDF made absolute, so that it loads from any folder.
fn scenario_seed(name: &str) -> Vec<u8> {
    let urdf = workspace().join("assets/robots/panda7/panda7.urdf");
    std::fs::read_to_string(workspace().join("scenarios").join(name))
        .expect("scenario")
        .replace(
            "urdf = \"../assets/robots/panda7/panda7.urdf\"",
            &format!("urdf = {urdf:?}"),
        )
        .into_bytes()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..config() })]

    #[test]
    fn scenario_loaders_never_panic_on_mutated_files(edits in edits()) {
        for name in ["peg.toml", "push.toml"] {
            let bytes = mutate(&scenario_seed(name), &edits);
            let (_dir, path) = scratch(name, &bytes);
            let _ = sim::peg::PegScenario::load(&path);
            let _ = sim::push::PushScenario::load(&path);
        }
        let suite = std::fs::read(workspace().join("scenarios/suite.toml")).expect("suite");
        let (_dir, path) = scratch("suite.toml", &mutate(&suite, &edits));
        let _ = sim::suite::Suite::load(&path);
    }

    #[test]
    fn the_urdf_loader_never_panics_on_mutated_files(edits in edits()) {
        let seed = std::fs::read(workspace().join("assets/robots/panda7/panda7.urdf"))
            .expect("urdf");
        let (_dir, path) = scratch("arm.urdf", &mutate(&seed, &edits));
        let model = sim::arm::ArmModel::from_urdf_file(
            &path,
            "link0",
            "peg_tip",
            nalgebra::Isometry3::identity(),
        );
        if model.is_ok() {
            // what loads as a model also builds a world, or says why not
            let _ = sim::robot::Rig::new(
                &sim::robot::RobotSpec::panda7(&path),
                None,
                &sim::world::PhysicsSettings::default(),
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..config() })]

    #[test]
    fn the_weights_loader_never_panics_on_mutated_weights_or_metadata(
        weights_edits in edits(),
        metadata_edits in edits(),
        which in 0..3usize,
    ) {
        let models = workspace().join("assets/models");
        let weights = std::fs::read(models.join("letters.safetensors")).expect("weights");
        let metadata = std::fs::read(models.join("letters.safetensors.json")).expect("metadata");
        // mutate the weights, the metadata, or both
        let weights = if which != 1 { mutate(&weights, &weights_edits) } else { weights };
        let metadata = if which != 0 { mutate(&metadata, &metadata_edits) } else { metadata };
        let (dir, path) = scratch("w.safetensors", &weights);
        std::fs::write(dir.path().join("w.safetensors.json"), metadata).expect("write");
        let _ = siamese::encoder::Encoder::load(&path, 2);
    }
}

/// The hand-found hostile files: each is refused with an error naming the file, except the
/// byte-order-marked CSV, which loads.
#[test]
fn the_stored_corpus_is_refused_with_errors_naming_the_file() {
    let dir = workspace().join("tests/fuzz-corpus");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).expect("tests/fuzz-corpus") {
        let path = entry.expect("entry").path();
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("")
            .to_string();
        let result: Result<(), String> = match path.extension().and_then(|e| e.to_str()) {
            Some("csv" | "npy" | "mat") => lfd_core::io::load_demos(&path)
                .map(|_| ())
                .map_err(|e| e.to_string()),
            Some("toml") if name.starts_with("scenario-peg") => sim::peg::PegScenario::load(&path)
                .map(|_| ())
                .map_err(|e| e.to_string()),
            Some("toml") => sim::push::PushScenario::load(&path)
                .map(|_| ())
                .map_err(|e| e.to_string()),
            Some("urdf") => sim::arm::ArmModel::from_urdf_file(
                &path,
                "link0",
                "peg_tip",
                nalgebra::Isometry3::identity(),
            )
            .map(|_| ())
            .map_err(|e| e.to_string()),
            _ => continue,
        };
        seen += 1;
        if name.contains("byte-order-mark") {
            assert!(result.is_ok(), "{name}: {result:?}");
        } else {
            let error = result.expect_err(&name);
            assert!(
                error.contains(&name),
                "{name}: the error does not name it: {error}"
            );
            println!("{name}: {error}");
        }
    }
    assert!(seen >= 10, "the corpus holds {seen} files");
}
