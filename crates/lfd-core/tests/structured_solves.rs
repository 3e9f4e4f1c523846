//! The structured solves (envelope, low rank) agree with the dense factor over a Theta grid
//! spanning the bounds, for the GP-DMP and the KMP, and fall back to dense where they cannot.

use lfd_core::gmm::{Gmm, GmmConfig};
use lfd_core::gmr;
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::letters::letter_demos;
use lfd_core::linalg::{SolveOptions, SolverKind};
use lfd_core::{Constraints, GpDmp, Theta, ThetaDerivatives, Trajectory, ViaPoint, Waypoint};
use nalgebra::{DMatrix, dvector};

const K_H: [f64; 9] = [0.1, 1.0, 6.0, 30.0, 200.0, 2e3, 2e4, 2e5, 1e6];
const LAMBDA: [f64; 6] = [1e-6, 1e-4, 1e-2, 1.0, 10.0, 1e3];

fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let scale = b.abs().max().max(f64::MIN_POSITIVE);
    (a - b).abs().max() / scale
}

fn kmp_case(n: usize) -> Kmp {
    let demos = letter_demos('G', 5, 0).expect("letters");
    let gmm = Gmm::fit_demos(&demos, &GmmConfig::default()).expect("gmm");
    let reference = gmr::regress(&gmm, &Trajectory::uniform_times(0.005, 2.0, n)).expect("gmr");
    let constraints = Constraints {
        start: Some(Waypoint::position(dvector![8.0, 10.0])),
        via: vec![ViaPoint {
            t: 1.2,
            point: Waypoint::position(dvector![8.0, -4.0]),
        }],
        end: Some(Waypoint::position(dvector![-3.0, 1.0])),
    };
    Kmp::new(&reference, &constraints, KmpConfig::default()).expect("kmp")
}

/// Over the Theta grid, `run(theta, structured?)` gives the trajectory and its derivatives;
/// the structured run must agree with the dense one to 1e-9 (mean) and 1e-7 (derivatives).
fn assert_agreement(
    what: &str,
    kind: impl Fn(Theta) -> SolverKind,
    run: impl Fn(Theta, bool) -> (Trajectory, ThetaDerivatives),
) {
    let mut rows = Vec::new();
    for k_h in K_H {
        for lambda in LAMBDA {
            let theta = Theta::new(k_h, lambda);
            let ((s, sd), (d, dd)) = (run(theta, true), run(theta, false));
            let mean = relative(s.positions(), d.positions());
            let dk = relative(&sd.k_h.positions, &dd.k_h.positions);
            let dl = relative(&sd.lambda.positions, &dd.lambda.positions);
            let kind = kind(theta);
            println!(
                "{what} k_h {k_h:8.1e} lambda {lambda:8.1e} {kind:?}: mean {mean:.1e} dk {dk:.1e} dl {dl:.1e}"
            );
            rows.push((theta, kind, mean, dk, dl));
        }
    }
    for (theta, kind, mean, dk, dl) in &rows {
        assert!(
            *mean <= 1e-9,
            "{what} {theta:?} {kind:?}: mean differs by {mean:.2e}"
        );
        assert!(
            *dk <= 1e-7 && *dl <= 1e-7,
            "{what} {theta:?} {kind:?}: derivatives {dk:.2e} {dl:.2e}"
        );
    }
}

#[test]
fn kmp_structured_solves_agree_with_dense() {
    let structured = kmp_case(200);
    let dense = structured.clone().with_solve_options(SolveOptions::DENSE);
    assert_agreement(
        "KMP",
        |theta| structured.solver_kind(theta).expect("kind"),
        |theta, with_structure| {
            let kmp = if with_structure { &structured } else { &dense };
            kmp.predict_with_derivatives(theta).expect("predict")
        },
    );
}

#[test]
fn dmp_structured_solves_agree_with_dense() {
    let demo = letter_demos('G', 1, 0).expect("letters").remove(0);
    let structured = GpDmp::fit(&demo).expect("fit");
    let dense = structured.clone().with_solve_options(SolveOptions::DENSE);
    let (start, goal) = (dvector![9.5, 7.0], dvector![6.0, 3.5]);
    assert_agreement(
        "DMP",
        |theta| structured.solver_kind(theta).expect("kind"),
        |theta, with_structure| {
            let dmp = if with_structure { &structured } else { &dense };
            dmp.adapt_with_derivatives(theta, &start, &goal)
                .expect("adapt")
        },
    );
}

#[test]
fn each_factor_is_chosen_where_its_structure_is_and_dense_in_between() {
    let kmp = kmp_case(200);
    let demo = letter_demos('G', 1, 0).expect("letters").remove(0);
    let dmp = GpDmp::fit(&demo).expect("fit");
    // wide kernel: low rank; narrow kernel: envelope; the default lambda holds Woodbury's bound
    assert_eq!(
        dmp.solver_kind(Theta::DEFAULT).unwrap(),
        SolverKind::LowRank
    );
    assert_eq!(
        kmp.solver_kind(Theta::DEFAULT).unwrap(),
        SolverKind::LowRank
    );
    assert_eq!(
        kmp.solver_kind(Theta::new(2e4, 1e-2)).unwrap(),
        SolverKind::Envelope
    );
    assert_eq!(
        dmp.solver_kind(Theta::new(2e4, 1e-2)).unwrap(),
        SolverKind::Envelope
    );
    // the fallback: a wide kernel with lambda so small that Woodbury's rounding could pass 1e-9
    // is solved densely, as is a mid kernel with neither structure
    assert_eq!(
        dmp.solver_kind(Theta::new(0.1, 1e-6)).unwrap(),
        SolverKind::Dense
    );
    assert_eq!(
        kmp.solver_kind(Theta::new(6.0, 1e-4)).unwrap(),
        SolverKind::Dense
    );
    assert_eq!(
        kmp.solver_kind(Theta::new(30.0, 1e-2)).unwrap(),
        SolverKind::Dense
    );
    // the options can forbid every structured factor
    let dense = kmp.clone().with_solve_options(SolveOptions::DENSE);
    assert_eq!(
        dense.solver_kind(Theta::DEFAULT).unwrap(),
        SolverKind::Dense
    );
}
