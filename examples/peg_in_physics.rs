//! Run the peg-in-hole scenario's first setting in physics: adapt the demonstration by a DMP in
//! the task frame — at the default `Theta`, and tuned by BO with the learned metric — execute
//! each with the 7-DoF arm in rapier and print the outcomes.
//!
//! `cargo run -p autolfd-tests --example peg_in_physics`

use harness::{Optimizer, Plan, TaskDemos, run_setting};
use lfd_core::Theta;
use sim::ScenarioFile as _;
use sim::peg::PegScenario;
use sim::task_frame::FrameChoice;
use tuner::{BoConfig, MetricKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/peg.toml");
    let scenario = PegScenario::load(&path)?;
    let demo = TaskDemos::new(&scenario, FrameChoice::Task)?;
    let setting = &scenario.settings[0];
    let weights = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/models/letters.safetensors");
    // the 2-D letter weights score a 3-D path over its three coordinate planes
    let (encoder, _) = siamese::encoder::Encoder::load(&weights, 2)?;
    let plans = [
        (
            "default Theta",
            Plan::Adapt(Optimizer::Fixed(Theta::DEFAULT)),
        ),
        (
            "BO, learned",
            Plan::Adapt(Optimizer::Bo(BoConfig::default())),
        ),
    ];
    for (label, plan) in plans {
        let run = run_setting(
            &scenario,
            &demo,
            setting,
            MetricKind::Learned,
            &plan,
            Some(&encoder),
            |_| {},
        )?;
        let o = &run.outcome;
        println!(
            "{label:>13}: {} (class {}), insertion depth {:.1} mm, lateral error {:.2} mm",
            if o.success {
                "inserted"
            } else {
                "not inserted"
            },
            o.class.name(),
            o.insertion_depth * 1e3,
            o.lateral_error * 1e3
        );
    }
    Ok(())
}
