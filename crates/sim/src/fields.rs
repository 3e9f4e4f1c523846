//! What the fields of scenario and suite files share: the positivity check and paths written
//! relative to the file.

use std::path::{Path, PathBuf};

/// The first of `fields` (name, value) that is not a positive finite number: its name and
/// what is wrong with it.
pub fn first_not_positive<'a>(fields: &[(&'a str, f64)]) -> Option<(&'a str, String)> {
    fields
        .iter()
        .find(|(_, value)| !(value.is_finite() && *value > 0.0))
        .map(|&(name, value)| (name, format!("must be a positive number, got {value}")))
}

/// `file` as written in the scenario at `scenario`: relative paths are relative to its folder.
pub fn beside(scenario: &Path, file: &Path) -> PathBuf {
    if file.is_relative() {
        scenario.parent().unwrap_or(Path::new(".")).join(file)
    } else {
        file.to_path_buf()
    }
}
