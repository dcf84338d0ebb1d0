//! Ctrl-C during a solve: the first stops it where it is, and everything asked for is written
//! from the solution so far, whole; a second, or one once the solve has ended, ends the program
//! at once. Every file grouprad writes goes into place whole or not at all, so a program ended
//! at once leaves none half-written (at most a hidden temporary file beside it).

use std::sync::atomic::{AtomicBool, Ordering};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Whether Ctrl-C has been pressed since [`catch`].
pub(crate) fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

#[cfg(unix)]
#[allow(unsafe_code)]
extern "C" fn on_interrupt(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::Relaxed);
    // SAFETY: `signal` is async-signal-safe (POSIX), as is an atomic store: the next Ctrl-C
    // takes the default action, ending the program.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
    }
}

/// From now on the first Ctrl-C is caught, for [`interrupted`] to tell.
#[cfg(unix)]
#[allow(unsafe_code)]
pub(crate) fn catch() {
    // SAFETY: the handler only stores to an atomic and resets its own disposition.
    unsafe {
        libc::signal(libc::SIGINT, on_interrupt as *const () as libc::sighandler_t);
    }
}

/// Ctrl-C ends the program again, at once.
#[cfg(unix)]
#[allow(unsafe_code)]
pub(crate) fn release() {
    // SAFETY: restores the default disposition.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
pub(crate) fn catch() {}

#[cfg(not(unix))]
pub(crate) fn release() {}
