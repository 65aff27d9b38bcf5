//! A last line for third-party decoders (DICOM's parser and codecs, TIFF): a panic inside
//! [`catch`] becomes one error naming the file, and prints nothing, where Rust would print a
//! backtrace and the process die. The readers put it around each third-party call, and
//! [`crate::volume::formats::open`] around everything; our own code checks every size first and
//! must never need it: the fuzz targets and tests/hostile.rs run the readers without the outer
//! guard, so a panic of ours is a finding. The fuzzing found these in third-party decoders
//! (dicom-transfer-syntax-registry 0.10.1's RLE and JPEG 2000 adapters index empty or short
//! fragments); [`caught`] counts them.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Once;

use crate::error::{Error, Result};

thread_local! {
    /// Inside [`catch`] on this thread: the panic hook stays quiet.
    static GUARDED: Cell<u32> = const { Cell::new(0) };
}

static CAUGHT: AtomicU64 = AtomicU64::new(0);

/// How many panics [`catch`] has turned into errors in this process.
pub fn caught() -> u64 {
    CAUGHT.load(Ordering::Relaxed)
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
        CAUGHT.fetch_add(1, Ordering::Relaxed);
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
