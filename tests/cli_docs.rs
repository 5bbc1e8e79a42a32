//! docs/cli.md stays true to the binary: every subcommand of `lipsync --help` has a section,
//! every long option of `lipsync <command> --help` appears in its section and every option the
//! section names exists; and the exit codes are the ones documented (1 for a failed command,
//! 2 for a usage error).
#![cfg(not(target_arch = "wasm32"))]

use std::path::Path;
use std::process::{Command, Output};

fn lipsync(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lipsync"))
        .args(args)
        .output()
        .expect("the lipsync binary runs")
}

fn help(args: &[&str]) -> String {
    let mut all = args.to_vec();
    all.push("--help");
    let out = lipsync(&all);
    assert!(out.status.success(), "lipsync {all:?} failed");
    String::from_utf8(out.stdout).expect("help is UTF-8")
}

/// The subcommands listed under "Commands:" in the top-level help.
fn subcommands() -> Vec<String> {
    help(&[])
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| *name != "help")
        .map(str::to_string)
        .collect()
}

/// Every `--long-option` named in `text`, without `--help` and `--version`.
fn long_options(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    while let Some(at) = text[i..].find("--") {
        let start = i + at + 2;
        let preceded_ok = i + at == 0 || !bytes[i + at - 1].is_ascii_alphanumeric();
        let end = text[start..]
            .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-'))
            .map_or(text.len(), |e| start + e);
        let name = &text[start..end];
        if preceded_ok
            && name.starts_with(|c: char| c.is_ascii_lowercase())
            && !matches!(name, "help" | "version")
            && !out.iter().any(|o| o == name)
        {
            out.push(name.to_string());
        }
        i = end.max(start);
    }
    out
}

fn docs() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/cli.md");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The text of the section `## \`lipsync <command>...` of docs/cli.md.
fn section<'a>(docs: &'a str, command: &str) -> &'a str {
    let heading = format!("## `lipsync {command}");
    let start = docs
        .find(&heading)
        .unwrap_or_else(|| panic!("docs/cli.md has no section {heading}`"));
    let rest = &docs[start + heading.len()..];
    let end = rest.find("\n## ").map_or(rest.len(), |e| e);
    &rest[..end]
}

#[test]
fn every_command_and_option_of_the_help_is_documented_and_nothing_else() {
    let docs = docs();
    let commands = subcommands();
    assert!(
        commands.len() >= 5,
        "expected train, synth, eval, inspect, validate: {commands:?}"
    );
    for command in &commands {
        let text = section(&docs, command);
        let in_help = long_options(&help(&[command]));
        for option in &in_help {
            assert!(
                text.contains(&format!("`--{option}")),
                "docs/cli.md, lipsync {command}: --{option} is in the help but not documented"
            );
        }
        for option in long_options(text) {
            assert!(
                in_help.contains(&option),
                "docs/cli.md, lipsync {command}: --{option} is documented but `lipsync {command} --help` has no such option"
            );
        }
    }
}

#[test]
fn a_failed_command_exits_1_and_a_usage_error_exits_2() {
    let missing = Path::new(env!("CARGO_TARGET_TMPDIR")).join("no-such-model.lsm");
    let failed = lipsync(&["inspect", missing.to_str().unwrap()]);
    assert_eq!(failed.status.code(), Some(1));
    let message = String::from_utf8_lossy(&failed.stderr);
    assert!(
        message.starts_with("error: ") && message.contains("no-such-model.lsm"),
        "{message}"
    );
    for usage in [
        &["synth"][..],
        &[
            "synth",
            "x.wav",
            "--model",
            "m.lsm",
            "--out",
            "o.csv",
            "--frobnicate",
        ],
        &["no-such-command"],
        &[
            "synth", "x.wav", "--model", "m.lsm", "--out", "o.csv", "--soft", "warm",
        ],
    ] {
        let out = lipsync(usage);
        assert_eq!(out.status.code(), Some(2), "lipsync {usage:?}");
    }
}
