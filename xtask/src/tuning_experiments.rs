//! `cargo xtask experiments letters`, experiments E2–E4 ([`harness::tuning_experiments`]):
//! runs them, writes `e2-e4-letters.md` and `.json`, and draws each case's adaptations and cost
//! curves.

use anyhow::Result;
use lfd_core::Theta;
use serde_json::json;
use tuner::MetricKind;

use harness::experiments::{ABRUPT_JERK_RATIO, DISTORTED_SHAPE, MISSED_CONSTRAINT};
use harness::tuning_experiments::{
    DrawPlan, TuningReport, cases, draw_tallies, initialisation_spread, optimizer, tuned_run,
};

use crate::args::{ExperimentArgs, demo_sets};
use crate::models::load_encoder;
use viz::experiments::Tuned;

/// Runs E2–E4 and writes `e2-e4-letters.md` and `.json` with figures into `args.out`.
pub fn run(args: &ExperimentArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)?;
    let (encoder, _) = load_encoder(args.weights.as_deref(), 2)?;
    // the objective the "learned" runs tune; their cuts are always of the plain `L`
    let learned_kind = if args.composite {
        MetricKind::LearnedConstrained
    } else {
        MetricKind::Learned
    };
    let tuner::Optimizer::Gd(gd) = tuner::Optimizer::of_kind(args.descent, None, 0)? else {
        anyhow::bail!(
            "--descent {}: give a gradient descent (gd, gd-ls, adam or adam-ls); E2–E4 run BO \
             beside it anyway",
            args.descent
        );
    };
    let sets = demo_sets(args)?;
    let cases = cases(&sets, 0, args.dmp_scaling)?;
    let mut runs = Vec::new();
    for case in &cases {
        let mut tuned = Vec::new();
        for bo in [false, true] {
            let tuning = optimizer(&gd, bo, Theta::DEFAULT, 0);
            for kind in [learned_kind, case.primitive.baseline()] {
                eprintln!("E2/E3 {} {} {}", case.name, tuning.kind(), kind.name());
                let (run, report, best) = tuned_run(case, kind, &tuning, &encoder)?;
                tuned.push((tuning.kind(), kind, report, best));
                runs.push(run);
            }
        }
        // Every run of this case scored the map with the same encoder; take that score.
        let scored = runs
            .iter()
            .find(|r: &&harness::tuning_experiments::TunedRun| r.case == case.name)
            .and_then(|r| r.shape_preserving_learned);
        let shape_preserving = case.shape_preserving()?.zip(scored);
        let tunings: Vec<Tuned> = tuned
            .iter()
            .map(|(optimizer, metric, report, best)| Tuned {
                optimizer: *optimizer,
                metric: *metric,
                report,
                best,
            })
            .collect();
        viz::experiments::e23_case(&args.out, case, learned_kind, &tunings, shape_preserving)?;
    }

    // E4: GD from random initial Theta (log-uniform in the bounds) vs BO with different seeds.
    let mut spreads = Vec::new();
    for case in [&cases[0], &cases[3]] {
        for bo in [false, true] {
            let name = optimizer(&gd, bo, Theta::DEFAULT, 0).kind().name();
            spreads.push(initialisation_spread(
                case,
                learned_kind,
                &gd,
                bo,
                args.inits,
                &encoder,
                |k| eprintln!("E4 {} {name} run {k}", case.name),
            )?);
        }
    }

    // E2/E3 over several constraint draws: one draw says little (the learned metric's landscape
    // changes with the draw and with the training run).
    let plan = DrawPlan {
        sets: &sets,
        scaling: args.dmp_scaling,
        draws: args.seeds,
        learned: learned_kind,
        gd,
    };
    let draws = draw_tallies(&plan, &runs, &encoder, |case, optimizer| {
        eprintln!("E2/E3 draws: {case} {optimizer}")
    })?;

    lfd_core::io::write_output(
        &args.out.join("e2-e4-letters.json"),
        serde_json::to_string_pretty(&json!({
            "thresholds": {"abrupt_jerk_ratio": ABRUPT_JERK_RATIO, "distorted_shape": DISTORTED_SHAPE, "missed_constraint": MISSED_CONSTRAINT},
            "tuned": runs,
            "e4": spreads,
            "e23_draws": draws,
        }))?
        .as_bytes(),
    )?;
    let report = TuningReport {
        tuned: &runs,
        e4: &spreads,
        e23_draws: &draws,
    };
    let md = report.markdown(learned_kind, args.seeds, args.inits);
    lfd_core::io::write_output(&args.out.join("e2-e4-letters.md"), md.as_bytes())?;
    out!("{md}")?;
    Ok(())
}
