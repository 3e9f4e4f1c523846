//! Keep limits while adapting letters: a bound cutting the top sixth of each adaptation and one
//! cutting a tenth off its left side over the middle of the skill, for the DMP (one
//! demonstration) and KMP (five), with a new start and end. Prints a Markdown table of the
//! violations before and after (relative to the letter's size), the shape change and the
//! solver's rows.
//!
//! `cargo run --release -p autolfd-tests --example limits_on_letters [-- DIR]` (DIR: a folder of
//! recorded letters as `<L>.mat|csv|npy`; default: the project's own handwriting, A to E)

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr;
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::{Constraints, ForcingScaling, GpDmp, Limited, Limits, Quantity, Theta, Trajectory};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sets: Vec<(String, Vec<Trajectory>)> = match std::env::args().nth(1) {
        Some(dir) => {
            let mut files: Vec<_> = std::fs::read_dir(&dir)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    matches!(
                        p.extension().and_then(|e| e.to_str()),
                        Some("mat" | "csv" | "npy")
                    )
                })
                .collect();
            files.sort();
            files
                .into_iter()
                .map(|p| {
                    let name = p
                        .file_stem()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .into_owned();
                    Ok((name, lfd_core::io::load_demos(&p)?))
                })
                .collect::<lfd_core::Result<_>>()?
        }
        None => ['A', 'B', 'C', 'D', 'E']
            .iter()
            .map(|&l| Ok((l.to_string(), lfd_core::letters::letter_demos(l, 5, 0)?)))
            .collect::<lfd_core::Result<_>>()?,
    };
    println!(
        "| letter | model | size | broken before | solver rows | dense grid | shape change (RMS) | rows / active | ms |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let theta = Theta::DEFAULT;
    for (name, demos) in &sets {
        let demo = &demos[0];
        let size = demo.extent();
        let shift = nalgebra::DVector::from_element(demo.dim(), 0.1 * size);
        let (start, end) = (demo.start() + &shift, demo.end() - &shift);
        // DMP
        let dmp = GpDmp::fit_scaled(demo, ForcingScaling::Similarity)?;
        let free = dmp.adapt(theta, &start, &end)?;
        let limits = cuts(&free);
        let clock = std::time::Instant::now();
        let limited = dmp.adapt_limited(theta, &start, &end, &limits, false)?;
        row(name, "dmp", &free, &limited, &limits, size, clock.elapsed());
        // KMP on five demonstrations
        let reference = gmr::reference_from_demos(
            &demos[..demos.len().min(5)],
            &GmmConfig::default(),
            gmr::DEFAULT_REFERENCE_POINTS,
        )?;
        let kmp = Kmp::new(
            &reference,
            &Constraints::start_end(start.clone(), end.clone()),
            KmpConfig::default(),
        )?;
        let free = kmp.predict(theta)?;
        let limits = cuts(&free);
        let clock = std::time::Instant::now();
        let limited = kmp.predict_limited(theta, &limits, false)?;
        row(name, "kmp", &free, &limited, &limits, size, clock.elapsed());
    }
    Ok(())
}

/// `y` kept below the top sixth and `x` right of the left tenth of `free`, over the middle
/// 70 % of the skill.
fn cuts(free: &Trajectory) -> Limits {
    let (t0, t1) = (free.start_time(), free.end_time());
    let (a, b) = (t0 + 0.15 * (t1 - t0), t0 + 0.85 * (t1 - t0));
    let range = |axis: usize| {
        let r = free.positions().row(axis);
        (r.min(), r.max())
    };
    let ((x0, x1), (y0, y1)) = (range(0), range(1));
    let text = format!(
        "y<={},x>={}@{a}:{b}",
        y1 - (y1 - y0) / 6.0,
        x0 + 0.1 * (x1 - x0)
    );
    Limits::parse_bounds(&text, Quantity::Position, 2).expect("bounds of finite numbers")
}

fn row(
    name: &str,
    model: &str,
    free: &Trajectory,
    limited: &Limited,
    limits: &Limits,
    size: f64,
    took: std::time::Duration,
) {
    let before = limits.violation(free).position / size;
    let e = &limited.enforcement;
    let rms = ((limited.trajectory.positions() - free.positions()).norm_squared()
        / free.len() as f64)
        .sqrt();
    println!(
        "| {name} | {model} | {size:.1} | {before:.3} | {:.1e} | {:.1e} | {:.3} | {} / {} | {:.1} |",
        e.solver_violation / size,
        e.dense.position / size,
        rms / size,
        e.rows,
        e.active,
        took.as_secs_f64() * 1e3
    );
}
