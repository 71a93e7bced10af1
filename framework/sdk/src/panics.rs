//! Running code that may panic on bad input (a third-party parser) without the user seeing
//! a panic: [`catch_quietly`] turns the panic into an error and keeps the panic hook (which
//! prints the message and a backtrace) from running for it.

use std::cell::Cell;
use std::panic::{AssertUnwindSafe, PanicHookInfo};
use std::sync::Once;

thread_local! {
    static QUIET: Cell<bool> = const { Cell::new(false) };
}

static FILTER: Once = Once::new();

/// Runs `f`; a panic inside it becomes `Err` with the panic's message, and nothing is
/// printed. Panics elsewhere, and on other threads, reach the hook as before.
///
/// The first call wraps the process's panic hook in a filter that skips panics of threads
/// inside `catch_quietly`; a hook set after that call replaces the filter.
pub fn catch_quietly<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    FILTER.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info: &PanicHookInfo<'_>| {
            if !QUIET.with(Cell::get) {
                previous(info);
            }
        }));
    });
    let was_quiet = QUIET.with(|q| q.replace(true));
    let result = std::panic::catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|q| q.set(was_quiet));
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".into())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::panic)]
    fn a_panic_becomes_an_error_and_later_code_runs_normally() {
        let e = catch_quietly(|| -> u32 { panic!("index 7 out of range") }).unwrap_err();
        assert_eq!(e, "index 7 out of range");
        assert_eq!(catch_quietly(|| 3), Ok(3));
        assert!(!QUIET.with(Cell::get));
    }
}
