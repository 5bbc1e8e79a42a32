//! Progress bars for long commands.

use crate::training::Progress;
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::Mutex;
use std::time::Instant;

/// Draws one bar per stage on stderr and prints each stage's time when it ends.
pub struct Bars {
    bar: Mutex<Option<(ProgressBar, String, Instant)>>,
}

impl Bars {
    pub fn new() -> Self {
        Self {
            bar: Mutex::new(None),
        }
    }
}

impl Progress for Bars {
    fn stage(&self, name: &str, total: u64) {
        let bar = ProgressBar::new(total);
        if let Ok(style) = ProgressStyle::with_template(
            "{msg:>20} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(name.to_string());
        if let Ok(mut b) = self.bar.lock() {
            *b = Some((bar, name.to_string(), Instant::now()));
        }
    }

    fn advance(&self, n: u64) {
        if let Ok(b) = self.bar.lock() {
            if let Some((bar, _, _)) = b.as_ref() {
                bar.inc(n);
            }
        }
    }

    fn finish_stage(&self) {
        if let Ok(mut b) = self.bar.lock() {
            if let Some((bar, name, start)) = b.take() {
                bar.finish_and_clear();
                eprintln!("{name:>20}: done in {:.1} s", start.elapsed().as_secs_f64());
            }
        }
    }
}
