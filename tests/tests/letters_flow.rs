//! From the project's own letters on disk to adapted trajectories and their costs, through the
//! public library API only.

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, DEFAULT_REFERENCE_POINTS};
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::{Constraints, GpDmp, Theta, ViaPoint, Waypoint, io, letters, metrics};
use nalgebra::dvector;

#[test]
fn letters_on_disk_adapt_with_dmp_and_kmp() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("A.mat");
    let demos = letters::letter_demos('A', 10, 42).unwrap();
    io::write_output(&path, &io::mat::to_bytes(&demos)).unwrap();
    let loaded = io::load_demos(&path).unwrap();
    assert_eq!(loaded.len(), 10);

    // DMP: new start and end
    let dmp = GpDmp::fit(&loaded[0]).unwrap();
    let (s, g) = (dvector![-4.0, -11.0], dvector![1.0, -1.0]);
    let out = dmp.adapt(Theta::new(1e4, 1e-4), &s, &g).unwrap();
    let c = Constraints::start_end(s, g);
    assert!(c.errors(&out).max() < 0.02 * loaded[0].extent());

    // KMP: five demos, start, via and end
    let reference = gmr::reference_from_demos(
        &loaded[..5],
        &GmmConfig::default(),
        DEFAULT_REFERENCE_POINTS,
    )
    .unwrap();
    let c = Constraints {
        start: Some(Waypoint::position(dvector![-6.0, -10.0])),
        via: vec![ViaPoint {
            t: 1.0,
            point: Waypoint::position(dvector![0.0, 10.0]),
        }],
        end: Some(Waypoint::position(dvector![-2.0, -3.0])),
    };
    let kmp = Kmp::new(&reference, &c, KmpConfig::default()).unwrap();
    let out = kmp.predict(Theta::DEFAULT).unwrap();
    assert!(
        c.errors(&out).max() < 0.01 * reference.mean.extent(),
        "{:?}",
        c.errors(&out)
    );
    let p = metrics::precisions(&reference.covariances).unwrap();
    let (mse, mle) = (
        metrics::mse(&out, &reference.mean).unwrap(),
        metrics::mle(&out, &reference.mean, &p).unwrap(),
    );
    assert!(mse.is_finite() && mle.is_finite() && mse > 0.0 && mle > 0.0);
}
