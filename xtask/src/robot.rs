//! `robot`: write a robot description the project generates itself.

use std::path::PathBuf;

use anyhow::{Context, Result};

/// Arguments of `robot`.
#[derive(clap::Args, Debug)]
pub struct RobotArgs {
    /// Which description: `iiwa14` (KUKA LBR iiwa 14 R820 from public data, generated meshes).
    #[arg(value_enum)]
    robot: BuiltinRobot,
    /// Folder to write into (created); default `assets/robots/<robot>`.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// The descriptions `robot` writes.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum BuiltinRobot {
    Iiwa14,
}

/// Writes the description and prints where.
pub fn run(args: &RobotArgs) -> Result<()> {
    let dir = args.out.clone().unwrap_or_else(|| match args.robot {
        BuiltinRobot::Iiwa14 => PathBuf::from("assets/robots/iiwa14"),
    });
    match args.robot {
        BuiltinRobot::Iiwa14 => sim::iiwa14::write(&dir)
            .with_context(|| format!("writing the iiwa14 description to {}", dir.display()))?,
    }
    println!("wrote {}", dir.join("iiwa14.urdf").display());
    Ok(())
}
