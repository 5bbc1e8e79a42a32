//! The `lipsync` command line: train, synthesise, evaluate and inspect models.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    lipsync_hmm::cli::main()
}

#[cfg(target_arch = "wasm32")]
fn main() {}
