//! The panic hook of the WebAssembly module.
//!
//! In wasm a panic aborts: JavaScript sees only `RuntimeError: unreachable`, and the object whose
//! method panicked stays borrowed for good. The hook, installed when the module is instantiated,
//! keeps the Rust message (`panicked at src/...: what went wrong`) for [`take_panic_message`] and
//! writes it to the console, so the AudioWorklet and the Web Worker can report what failed
//! before they replace the poisoned engine.

use std::sync::{Mutex, Once};

use wasm_bindgen::prelude::*;

static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);
static INSTALL: Once = Once::new();

fn slot() -> std::sync::MutexGuard<'static, Option<String>> {
    // A panic while the slot was held cannot leave a half-written Option behind.
    LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner())
}

/// Installs the hook (once; later calls do nothing). It runs by itself when the wasm module is
/// instantiated; native code may call it too, the previous hook still runs after it.
#[cfg_attr(target_arch = "wasm32", wasm_bindgen(start))]
pub fn install_panic_hook() {
    INSTALL.call_once(|| {
        #[cfg(not(target_arch = "wasm32"))]
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            *slot() = Some(info.to_string());
            #[cfg(target_arch = "wasm32")]
            console_error_panic_hook::hook(info);
            #[cfg(not(target_arch = "wasm32"))]
            previous(info);
        }));
    });
}

/// The message of the last panic (with its source location), once: the next call returns
/// `undefined` until another panic happens.
#[wasm_bindgen(js_name = takePanicMessage)]
pub fn take_panic_message() -> Option<String> {
    slot().take()
}

/// Held by the unit tests that panic on purpose: the hook's slot is global, so a panic in a
/// parallel test would replace the message under test.
#[cfg(test)]
pub(crate) static PANICKING_TESTS: Mutex<()> = Mutex::new(());

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_message_of_a_panic_is_kept_once() {
        let _serial = PANICKING_TESTS.lock().unwrap_or_else(|e| e.into_inner());
        install_panic_hook();
        let _ = take_panic_message();
        let caught = std::panic::catch_unwind(|| panic!("the model table is empty"));
        assert!(caught.is_err());
        let message = take_panic_message().expect("the hook kept the message");
        assert!(message.contains("the model table is empty"), "{message}");
        assert!(message.contains("src/wasm/panic.rs"), "{message}");
        assert_eq!(take_panic_message(), None);
    }
}
