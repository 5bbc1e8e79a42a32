//! The command-line tools some tests drive (ffmpeg, espeak-ng, sox). `tools/setup/ensure.sh`
//! installs them for `npm test`. Without one, a test says SKIP and passes on a developer's
//! machine, but under `CI=true` it fails: a check must not pass by not running.

use std::process::Command;

/// Whether `tool` runs (`tool -version` for ffmpeg, `tool --version` otherwise).
pub fn have(tool: &str) -> bool {
    let flag = if tool == "ffmpeg" {
        "-version"
    } else {
        "--version"
    };
    Command::new(tool)
        .arg(flag)
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether this run is CI, where a missing prerequisite is a failure.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// A prerequisite of `test` is missing (`why`): panics under CI, else prints SKIP. The caller
/// returns after it.
pub fn missing(test: &str, why: &str) {
    assert!(
        !in_ci(),
        "{test}: {why}, and CI=true does not allow skipping (tools/setup/ensure.sh installs it)"
    );
    eprintln!("SKIP {test}: {why} (tools/setup/ensure.sh installs it)");
}

/// True when every tool in `tools` runs; otherwise reports them as [`missing`] and returns false.
pub fn require(test: &str, tools: &[&str]) -> bool {
    let absent: Vec<&str> = tools.iter().copied().filter(|t| !have(t)).collect();
    if absent.is_empty() {
        return true;
    }
    missing(test, &format!("{} not on PATH", absent.join(" and ")));
    false
}
