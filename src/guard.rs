//! A last line for third-party decoders (DICOM codecs, TIFF, gzip): a panic inside [`catch`]
//! becomes one error naming the file, and prints nothing, where Rust would print a backtrace
//! and the process die. Our own readers check every size first and should never need it; the
//! fuzz targets hold them to that.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Once;

use crate::error::{Error, Result};

thread_local! {
    /// Inside [`catch`] on this thread: the panic hook stays quiet.
    static GUARDED: Cell<u32> = const { Cell::new(0) };
}

/// Runs `f`; a panic in it becomes `Error::BadFile` for `path`.
pub fn catch<T>(path: &Path, f: impl FnOnce() -> Result<T>) -> Result<T> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if GUARDED.with(|g| g.get()) == 0 {
                previous(info);
            }
        }));
    });
    GUARDED.with(|g| g.set(g.get() + 1));
    let r = catch_unwind(AssertUnwindSafe(f));
    GUARDED.with(|g| g.set(g.get() - 1));
    r.unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "unknown".into());
        Err(Error::BadFile {
            path: path.to_path_buf(),
            msg: format!("the decoder failed on this file ({msg})"),
        })
    })
}
