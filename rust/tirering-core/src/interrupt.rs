//! Ctrl-C for long calls. The core polls [`check`] at safe points — once per time
//! step, per contact solve, per kernel mode, per Monte-Carlo sample — and stops with
//! [`Error::Interrupted`] once [`request`] was called. The flag is process-wide: the
//! binding sets it when Python reports a pending KeyboardInterrupt during a detached
//! call, waits for that call to stop, and clears it ([`clear`]); any other core call
//! running at that moment stops as well, as a Ctrl-C of the process should.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Ask every running core call to stop at its next safe point.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Withdraw the request (after the interrupted call has returned).
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}

/// Whether a stop was requested.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// `Err(Error::Interrupted)` once a stop was requested.
#[inline]
pub fn check() -> Result<()> {
    if requested() {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}
