//! The README's paths and commands exist: every repository path it names (in code or a link)
//! is there, every script it runs is executable, every `npm` script is in package.json, and
//! every `lipsync` command line uses a subcommand and options the binary has. Paths that a
//! build or an import creates (corpora/, target/, web/pkg/, test-results/) are not checked.
#![cfg(not(target_arch = "wasm32"))]

use std::path::{Path, PathBuf};
use std::process::Command;

/// Places the README may name that a build, an import or a test run creates.
const GENERATED: [&str; 4] = ["corpora/", "target/", "web/pkg", "test-results/"];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn readme() -> String {
    std::fs::read_to_string(repo().join("README.md")).expect("README.md reads")
}

/// Inline code spans, and the lines of fenced blocks marked `sh`, of a Markdown text.
fn code(markdown: &str) -> (Vec<String>, Vec<String>) {
    let (mut inline, mut shell) = (Vec::new(), Vec::new());
    let mut fence: Option<bool> = None;
    for line in markdown.lines() {
        if let Some(rest) = line.strip_prefix("```") {
            fence = match fence {
                None => Some(rest.trim() == "sh"),
                Some(_) => None,
            };
            continue;
        }
        match fence {
            Some(true) => shell.push(line.split(" #").next().unwrap_or("").trim().to_string()),
            Some(false) => {}
            None => {
                let mut parts = line.split('`');
                parts.next();
                while let (Some(span), Some(_)) = (parts.next(), parts.next()) {
                    inline.push(span.to_string());
                }
            }
        }
    }
    (inline, shell)
}

/// Targets of Markdown links and images that are not web addresses.
fn link_targets(markdown: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in markdown.match_indices("](") {
        let rest = &markdown[i + 2..];
        if let Some(end) = rest.find(')') {
            let target = rest[..end].split('#').next().unwrap_or("");
            if !target.is_empty() && !target.contains("://") {
                out.push(target.to_string());
            }
        }
    }
    out
}

/// Words of a code span or command that look like relative repository paths.
fn path_like(text: &str) -> Vec<String> {
    text.split(|c: char| c.is_whitespace() || "(),;'\"".contains(c))
        .filter(|w| w.contains('/') && !w.contains("://") && !w.starts_with(['/', '.', '-', '$']))
        .filter(|w| {
            w.chars()
                .all(|c| c.is_ascii_alphanumeric() || "/._-".contains(c))
        })
        .map(|w| w.trim_end_matches('.').to_string())
        .collect()
}

fn lipsync_help(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_lipsync"))
        .args(args)
        .arg("--help")
        .output()
        .expect("lipsync runs");
    assert!(out.status.success(), "lipsync {args:?} --help failed");
    String::from_utf8(out.stdout).expect("UTF-8 help")
}

fn npm_scripts() -> String {
    std::fs::read_to_string(repo().join("package.json")).expect("package.json reads")
}

fn check_command(line: &str, problems: &mut Vec<String>) {
    let words: Vec<&str> = line
        .split_whitespace()
        .skip_while(|w| w.contains('=') && !w.starts_with('-'))
        .collect();
    match words.as_slice() {
        ["npm", "start" | "test", ..] | ["npm", "run", ..] => {
            let script = if words[1] == "run" {
                words.get(2).copied().unwrap_or("")
            } else {
                words[1]
            };
            if !npm_scripts().contains(&format!("\"{script}\":")) {
                problems.push(format!("`{line}`: package.json has no script {script}"));
            }
        }
        ["lipsync", sub, rest @ ..] => {
            let top = lipsync_help(&[]);
            if !top
                .lines()
                .any(|l| l.split_whitespace().next() == Some(sub))
            {
                problems.push(format!("`{line}`: lipsync has no command {sub}"));
                return;
            }
            let help = lipsync_help(&[sub]);
            for option in rest.iter().filter(|w| w.starts_with("--")) {
                if !help.contains(&format!("{option} ")) && !help.contains(&format!("{option}\n")) {
                    problems.push(format!("`{line}`: lipsync {sub} has no option {option}"));
                }
            }
        }
        [script, ..] if script.starts_with("tools/") => {
            let path = repo().join(script);
            let executable = std::fs::metadata(&path).is_ok_and(|m| {
                use std::os::unix::fs::PermissionsExt;
                m.permissions().mode() & 0o111 != 0
            });
            if !executable {
                problems.push(format!("`{line}`: {script} is not an executable script"));
            }
        }
        _ => {}
    }
}

fn is_generated(path: &str) -> bool {
    GENERATED.iter().any(|g| path.starts_with(g))
}

#[test]
fn every_path_and_command_in_the_readme_exists() {
    let text = readme();
    let (inline, shell) = code(&text);
    let mut problems = Vec::new();
    let mut paths: Vec<String> = link_targets(&text);
    for span in inline.iter().chain(&shell) {
        paths.extend(path_like(span));
    }
    let mut checked = 0;
    for p in paths.iter().filter(|p| !is_generated(p)) {
        checked += 1;
        if !Path::new(&repo()).join(p).exists() {
            problems.push(format!("{p} does not exist"));
        }
    }
    let mut commands = 0;
    for line in inline.iter().chain(&shell).filter(|l| !l.is_empty()) {
        commands += 1;
        check_command(line, &mut problems);
    }
    assert!(
        checked >= 10 && commands >= 10,
        "only {checked} paths and {commands} code lines found: is the parser still right?"
    );
    assert!(problems.is_empty(), "README.md:\n{}", problems.join("\n"));
}

#[test]
fn the_readme_is_a_short_guide() {
    let lines = readme().lines().count();
    assert!(lines < 150, "README.md has {lines} lines (at most 149)");
}

/// The documents (and the benchmark code, whose text ends up in printed tables) speak of the
/// project only: not of the work sessions that made it, nor of an issue tracker the repository
/// does not contain.
#[test]
fn the_docs_speak_of_the_project_only() {
    let mut files = vec![repo().join("README.md")];
    let listed = |dir: &str, exts: &[&str]| -> Vec<PathBuf> {
        std::fs::read_dir(repo().join(dir))
            .unwrap_or_else(|e| panic!("{dir}: {e}"))
            .map(|entry| entry.expect("directory entry").path())
            .filter(|p| p.extension().is_some_and(|e| exts.iter().any(|x| e == *x)))
            .collect()
    };
    files.extend(listed("docs", &["md"]));
    files.extend(listed("bench", &["md", "mjs"]));
    files.extend(listed("bench/web", &["js", "html"]));
    let mut problems = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).expect("reads");
        for (n, line) in text.lines().enumerate() {
            let hit = line
                .split(|c: char| !c.is_ascii_alphanumeric())
                .map(str::to_ascii_lowercase)
                .find(|w| matches!(w.as_str(), "session" | "sessions" | "issue" | "issues"));
            if let Some(word) = hit {
                let name = path.strip_prefix(repo()).unwrap_or(path).display();
                problems.push(format!("{name}:{}: '{word}'", n + 1));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_checker_finds_paths_and_commands() {
    let (inline, shell) = code("Run `npm run x` and `tools/a/run.sh --out corpora/y`.\n```sh\nlipsync eval --corpus c # note\n```\n[d](docs/d.md) ![s](docs/s.png) [w](https://e.org)\n");
    assert_eq!(inline, ["npm run x", "tools/a/run.sh --out corpora/y"]);
    assert_eq!(shell, ["lipsync eval --corpus c"]);
    assert_eq!(
        link_targets("[d](docs/d.md) ![s](docs/s.png) [w](https://e.org)"),
        ["docs/d.md", "docs/s.png"]
    );
    assert_eq!(
        path_like("tools/a/run.sh --out corpora/y"),
        ["tools/a/run.sh", "corpora/y"]
    );
    assert!(is_generated("corpora/y"));
    let mut problems = Vec::new();
    check_command("npm run no-such-script", &mut problems);
    check_command("lipsync synth a.wav --no-such-option", &mut problems);
    check_command("tools/no/such.sh", &mut problems);
    assert_eq!(problems.len(), 3, "{problems:?}");
}
