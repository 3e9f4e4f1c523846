//! `cargo xtask cli-reference`: the command reference (`docs/cli.md`) written from the clap
//! definitions themselves, so it cannot drift from what the commands accept (a test compares).

use std::fmt::Write as _;

use anyhow::{Context, Result};
use clap::{Arg, ArgAction, Command};

/// Where the reference lives, relative to the repository.
pub const PATH: &str = "docs/cli.md";

/// The markdown reference of `command` and every subcommand below it.
pub fn render(mut command: Command) -> String {
    command.build();
    let mut md = String::from(
        "# Command reference\n\n\
         Generated from the command line's own definitions by `cargo xtask cli-reference`; \
         a test fails when it is stale. `cargo xtask <command> --help` prints the same.\n",
    );
    for sub in shown(&command) {
        section(&mut md, "cargo xtask", sub, 2);
    }
    md
}

fn section(md: &mut String, parent: &str, command: &Command, depth: usize) {
    let name = format!("{parent} {}", command.get_name());
    let _ = writeln!(md, "\n{} `{name}`\n", "#".repeat(depth));
    if let Some(about) = command.get_long_about().or(command.get_about()) {
        let _ = writeln!(md, "{about}\n");
    }
    let usage = command
        .clone()
        .bin_name(&name)
        .render_usage()
        .to_string()
        .replace("Usage: ", "");
    let _ = writeln!(md, "```text\n{usage}\n```");
    let arguments: Vec<&Arg> = command
        .get_arguments()
        .filter(|a| !a.is_hide_set() && a.get_id() != "help" && a.get_id() != "version")
        .collect();
    if !arguments.is_empty() {
        md.push('\n');
    }
    for arg in arguments {
        let _ = writeln!(md, "- {}", describe(arg));
    }
    for sub in shown(command) {
        section(md, &name, sub, depth + 1);
    }
}

/// The subcommands a user is shown (clap's generated `help` is not one).
fn shown(command: &Command) -> impl Iterator<Item = &Command> {
    command
        .get_subcommands()
        .filter(|c| !c.is_hide_set() && c.get_name() != "help")
}

/// One argument: its spelling, then its help with the default and the accepted values.
fn describe(arg: &Arg) -> String {
    let value = arg
        .get_value_names()
        .map(|names| {
            names
                .iter()
                .map(|n| format!("<{n}>"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .unwrap_or_else(|| format!("<{}>", arg.get_id().as_str().to_uppercase()));
    let takes_value = !matches!(
        arg.get_action(),
        ArgAction::SetTrue | ArgAction::SetFalse | ArgAction::Count
    );
    let spelling = if arg.is_positional() {
        value
    } else {
        let flag = match (arg.get_short(), arg.get_long()) {
            (Some(s), Some(l)) => format!("-{s}, --{l}"),
            (None, Some(l)) => format!("--{l}"),
            (Some(s), None) => format!("-{s}"),
            (None, None) => arg.get_id().to_string(),
        };
        if takes_value {
            format!("{flag} {value}")
        } else {
            flag
        }
    };
    let mut text = format!("`{spelling}`");
    let mut help = arg
        .get_long_help()
        .or(arg.get_help())
        .map(|h| h.to_string().replace('\n', " "))
        .unwrap_or_default();
    if !help.is_empty() && !help.ends_with(['.', ')', ':']) {
        help.push('.');
    }
    if !help.is_empty() {
        let _ = write!(text, ": {help}");
    }
    let possible: Vec<String> = arg
        .get_possible_values()
        .iter()
        .filter(|v| !v.is_hide_set())
        .map(|v| format!("`{}`", v.get_name()))
        .collect();
    if takes_value && !possible.is_empty() {
        let _ = write!(text, " Values: {}.", possible.join(", "));
    }
    let defaults: Vec<String> = arg
        .get_default_values()
        .iter()
        .map(|v| v.to_string_lossy().into_owned())
        .collect();
    if takes_value && !defaults.is_empty() {
        let _ = write!(text, " Default: `{}`.", defaults.join(","));
    }
    if arg.is_required_set() {
        text.push_str(" Required.");
    }
    if matches!(arg.get_action(), ArgAction::Append) && !help.to_lowercase().contains("repeatable")
    {
        text.push_str(" Repeatable.");
    }
    text
}

/// Writes the reference into the repository (`docs/cli.md`), replacing the file whole.
pub fn write(command: Command) -> Result<()> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(PATH);
    let staged = lfd_core::io::StagedOutput::new(&path)?;
    std::fs::write(staged.path(), render(command))
        .with_context(|| format!("writing {}", path.display()))?;
    staged.commit()?;
    outln!("wrote {PATH}")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    /// `docs/cli.md` says what the command line accepts today.
    #[test]
    fn the_committed_reference_is_current() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(super::PATH);
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        let current = super::render(crate::Cli::command());
        assert!(
            committed == current,
            "{} is stale: run `cargo xtask cli-reference` and commit it",
            path.display()
        );
    }

    /// Every command and flag is in the reference, with its help.
    #[test]
    fn the_reference_covers_every_command_and_flag() {
        let md = super::render(crate::Cli::command());
        for heading in [
            "## `cargo xtask sim`",
            "### `cargo xtask sim peg`",
            "## `cargo xtask regress`",
            "## `cargo xtask tune`",
        ] {
            assert!(md.contains(heading), "{heading}");
        }
        assert!(md.contains("`--optimizer <OPTIMIZER>`"));
        assert!(md.contains("`gd-ls`") && md.contains("`adam-ls`") && !md.contains("`fixed`"));
        assert!(md.contains("`learned-constrained`"));
    }
}
