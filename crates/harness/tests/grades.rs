//! E1's displacement grades: each moves a drawn setting's start and end by its share of the
//! letter's size, `near` draws the settings E1 always drew, and a grade list parses or is
//! refused with the reason.

use harness::experiments::{DemoSet, Grade, dmp_case, kmp_case};
use lfd_core::ForcingScaling;

fn letter(c: char) -> DemoSet {
    DemoSet {
        name: c.to_string(),
        demos: lfd_core::letters::letter_demos(c, 10, 0).unwrap(),
    }
}

/// The distance of each of `case`'s desired endpoints from the reference's own, over the
/// reference's size.
fn displacements(case: &harness::experiments::Case) -> [f64; 2] {
    let (r, c) = (case.reference(), case.constraints());
    let size = r.extent();
    let start = c.start.as_ref().unwrap().position.clone();
    let end = c.end.as_ref().unwrap().position.clone();
    [
        (start - r.start()).norm() / size,
        (end - r.end()).norm() / size,
    ]
}

#[test]
fn every_grade_moves_the_endpoints_by_its_share_of_the_size() {
    let set = letter('G');
    for grade in Grade::ALL {
        let (lo, hi) = grade.endpoint_range();
        for seed in 0..8 {
            for case in [
                dmp_case(&set, seed, grade, ForcingScaling::PerAxis).unwrap(),
                kmp_case(&set, seed, grade).unwrap(),
            ] {
                for d in displacements(&case) {
                    assert!(
                        (lo - 1e-9..=hi + 1e-9).contains(&d),
                        "{}: moved {d:.3} of the size, not {lo}–{hi}",
                        case.name
                    );
                }
            }
        }
    }
}

#[test]
fn near_draws_keep_their_names_and_farther_grades_are_named() {
    let set = letter('A');
    let near = dmp_case(&set, 3, Grade::Near, ForcingScaling::PerAxis).unwrap();
    let far = kmp_case(&set, 3, Grade::Far).unwrap();
    let extrapolation = kmp_case(&set, 3, Grade::Extrapolation).unwrap();
    assert_eq!(near.name, "A-dmp-seed3");
    assert_eq!(far.name, "A-kmp-far-seed3");
    assert_eq!(extrapolation.name, "A-kmp-extrapolation-seed3");
    // the same seed draws the same directions: a farther grade moves the same way, farther
    let (f, e) = (displacements(&far), displacements(&extrapolation));
    assert!(e[0] > f[0] && e[1] > f[1], "far {f:?}, extrapolation {e:?}");
}

#[test]
fn a_grade_list_parses_and_a_wrong_name_is_refused() {
    assert_eq!(Grade::list("all").unwrap(), Grade::ALL.to_vec());
    assert_eq!(
        Grade::list("far, near,far").unwrap(),
        vec![Grade::Near, Grade::Far]
    );
    let e = Grade::list("near,distant").unwrap_err().to_string();
    assert!(
        e.contains("`distant`") && e.contains("extrapolation"),
        "{e}"
    );
}
