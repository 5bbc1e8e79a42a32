//! Command-line interface (native only).

use std::process::ExitCode;

/// Entry point of the `lipsync` binary.
pub fn main() -> ExitCode {
    ExitCode::SUCCESS
}
