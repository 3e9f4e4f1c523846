//! What every task's scenario file shares: [`ScenarioFile`] (loading and checking), reading
//! TOML with located errors, paths relative to the file, the default arm.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::error::{Result, SimError};
use crate::robot::{RobotSpec, ToolSpec};

/// A task read from a scenario file: its arm and tool, its seed and settings (a command line
/// may override them), and the checks a file passes before any run.
pub trait ScenarioFile: crate::task::Task + serde::de::DeserializeOwned {
    /// The arm and the tool it holds.
    fn arm_mut(&mut self) -> (&mut RobotSpec, Option<&mut ToolSpec>);
    /// The scenario's seed, to read or to override.
    fn seed_mut(&mut self) -> &mut u64;
    /// The scenario's settings, to run a selection of them.
    fn settings_mut(&mut self) -> &mut Vec<Self::Setting>;
    /// Checks every value; errors name the field.
    fn validate(&self, path: &Path) -> Result<()>;
    /// Refuses a scenario whose demonstration or settings put the tool where the arm cannot
    /// place it, or an object inside the arm's base; the error names the field.
    fn check_reach(&self, path: &Path) -> Result<()>;
    /// Where the tool must go, the demonstration's start first (the arm's home is solved for
    /// all of them).
    fn reach_targets(&self) -> Vec<Isometry3<f64>>;

    /// Reads and checks a scenario file.
    fn load(path: &Path) -> Result<Self> {
        Self::load_with_packages(path, &[])
    }

    /// Reads and checks a scenario file, with `package_paths` searched for `package://` meshes
    /// after the scenario's own.
    fn load_with_packages(path: &Path, package_paths: &[PathBuf]) -> Result<Self> {
        let mut scenario: Self = read_toml(path)?;
        scenario.arm_mut().0.locate_beside(path, package_paths);
        scenario.validate(path)?;
        let targets = scenario.reach_targets();
        let (robot, tool) = scenario.arm_mut();
        robot
            .resolve_home(tool, &targets)
            .map_err(|e| arm_error(path, e))?;
        scenario.check_reach(path)?;
        Ok(scenario)
    }
}

/// The [`ScenarioFile`] accessors of a scenario whose fields are `robot`, `tool`, `seed` and
/// `settings`.
macro_rules! scenario_fields {
    () => {
        fn arm_mut(&mut self) -> (&mut RobotSpec, Option<&mut ToolSpec>) {
            (&mut self.robot, self.tool.as_mut())
        }

        fn seed_mut(&mut self) -> &mut u64 {
            &mut self.seed
        }

        fn settings_mut(&mut self) -> &mut Vec<Self::Setting> {
            &mut self.settings
        }
    };
}
pub(crate) use scenario_fields;

/// The error for `field` of the scenario at `path`.
pub(crate) fn field_error(path: &Path, field: &str, message: impl std::fmt::Display) -> SimError {
    SimError::Scenario {
        path: path.to_path_buf(),
        field: field.to_string(),
        message: message.to_string(),
    }
}

/// A validation message of the table `table` as a scenario error naming its field: the
/// dotted field the message starts with (`hole.clearance: ...`), else the table.
pub(crate) fn table_error(path: &Path, table: &str, message: impl std::fmt::Display) -> SimError {
    let message = message.to_string();
    let named = message
        .split_once(": ")
        .filter(|(field, _)| field.starts_with(table) && !field.contains(' '));
    match named {
        Some((field, rest)) => field_error(path, field, rest),
        None => field_error(path, table, message.as_str()),
    }
}

/// An error building the scenario's arm as a scenario error naming the field its message
/// starts with (`robot.home: ...`, `tool.width: ...`); a URDF error keeps naming the URDF.
pub(crate) fn arm_error(path: &Path, error: SimError) -> SimError {
    match error {
        SimError::Invalid(message) | SimError::Unreachable(message) => {
            let named = message.split_once(": ").filter(|(field, _)| {
                (field.starts_with("robot.") || field.starts_with("tool.")) && !field.contains(' ')
            });
            match named {
                Some((field, rest)) => field_error(path, field, rest),
                None => field_error(path, "robot", message),
            }
        }
        other => other,
    }
}

/// Reads a TOML file into `T`; a syntax or schema error names the file and line.
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| {
        let Some(span) = e.span() else {
            return field_error(path, "-", e.message());
        };
        let before = &text[..span.start.min(text.len())];
        let line = before.matches('\n').count() + 1;
        field_error(
            path,
            &field_at(before, e.message()),
            format!("{} (line {line})", e.message()),
        )
    })
}

/// The dotted field an error at the end of `before` concerns: the table whose header comes
/// last before it, and the key an "unknown field" message names (`-` for the file as a whole).
fn field_at(before: &str, message: &str) -> String {
    let table = before
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|header| {
            header
                .trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string()
        });
    let key = message
        .strip_prefix("unknown field `")
        .and_then(|rest| rest.split_once('`'))
        .map(|(key, _)| key.to_string())
        .or_else(|| {
            // the key on the error's own line (a bad value)
            let line = before.rsplit('\n').next().unwrap_or("");
            line.split_once('=')
                .map(|(key, _)| key.trim().to_string())
                .filter(|key| !key.is_empty() && !key.starts_with('['))
        });
    match (table, key) {
        (Some(table), Some(key)) => format!("{table}.{key}"),
        (Some(table), None) => table,
        (None, Some(key)) => key,
        (None, None) => "-".into(),
    }
}

/// Checks a scripted demonstration's timing, shared by both tasks: at least 1 s, 10–1000 Hz,
/// and no more points than a primitive factors. `bad(field, message)` makes the error.
pub(crate) fn check_timing(
    duration: f64,
    rate: f64,
    bad: impl Fn(&str, &str) -> SimError,
) -> Result<()> {
    if !(duration.is_finite() && duration >= 1.0) {
        return Err(bad("duration", "must be at least 1 s"));
    }
    if !(rate.is_finite() && (10.0..=1000.0).contains(&rate)) {
        return Err(bad("rate", "must be between 10 and 1000 Hz"));
    }
    let points = duration * rate;
    if points > lfd_core::linalg::MAX_DENSE_SYSTEM as f64 {
        return Err(bad(
            "duration",
            &format!(
                "{duration:e} s at {rate} Hz is {points:.3e} points; a primitive factors at most \
                 {} (shorten the demonstration or lower its rate)",
                lfd_core::linalg::MAX_DENSE_SYSTEM
            ),
        ));
    }
    Ok(())
}
