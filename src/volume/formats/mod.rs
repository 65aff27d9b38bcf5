//! Volume files people have: one entry point ([`open`]) that picks the reader by content, then
//! by extension. Each reader parses its header into the volume's facts and where its voxels
//! are; one shared path reads, decodes and finishes them. The pieces, one file each:
//! detection (`detect`), the load options (`options`), byte streams and the size checks every
//! reader shares (`stream`: declared sizes before allocating, compressed streams read no
//! further than declared), decoding and finishing (`decode`); then the readers. A bad file
//! gets one error line.

mod decode;
mod detect;
pub mod dicom;
pub mod guard;
pub mod metaimage;
pub mod nifti;
pub mod nrrd;
mod options;
pub mod raw;
mod stream;
pub mod tiff;
#[cfg(target_arch = "wasm32")]
mod wasm_libc;

use std::path::Path;

use crate::files;
use std::sync::atomic::{AtomicU64, Ordering};

pub use detect::{detect, looks_like_volume, Format, EXTENSIONS};
pub use options::LoadOptions;
pub use stream::MAX_DATA_BYTES;

use crate::error::{Error, Result};
use crate::volume::Volume;

/// Loads any volume file [`detect`] knows, counting the bytes read into `progress` (out of the
/// file's size, or the folder's files' sizes).
/// A panic in a decoder becomes one error line (see [`crate::guard`]).
pub fn open(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    guard::catch(path, || open_unguarded(path, opts, progress))
}

/// [`open`] without the panic guard: for the fuzz targets and the hostile-file tests, where a
/// panic is a finding, not an error line.
pub fn open_unguarded(
    path: &Path,
    opts: &LoadOptions,
    progress: Option<&AtomicU64>,
) -> Result<Volume> {
    if opts.downsample == Some(0) {
        return Err(Error::BadDownsample(0));
    }
    if opts.part.is_some() && opts.downsample.is_some_and(|n| n > 1) {
        return Err(Error::Distributed(
            "--downsample is not offered with slabs: each rank would average its own layers".into(),
        ));
    }
    match detect(path)? {
        Format::Raw => raw::load_raw_with_progress(path, opts, progress),
        Format::Nrrd => nrrd::load(path, opts, progress),
        Format::MetaImage => metaimage::load(path, opts, progress),
        Format::Nifti => nifti::load(path, opts, progress),
        Format::Dicom => dicom::load(path, opts, progress),
        Format::Tiff => tiff::load(path, opts, progress),
    }
}

/// Loads `data` as a file named `name` (its extension and content pick the reader), alone in a
/// fresh folder of its own in memory ([`files::mount`]), unguarded: the fuzz targets' and the
/// hostile-file tests' entry. The folder is unmounted afterwards.
pub fn load_bytes(name: &str, data: &[u8]) -> Result<Volume> {
    load_bytes_with(name, data, &LoadOptions::default())
}

/// [`load_bytes`] with options (a slab of the file, say).
pub fn load_bytes_with(name: &str, data: &[u8], opts: &LoadOptions) -> Result<Volume> {
    use std::sync::atomic::AtomicUsize;
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let dir = std::path::PathBuf::from(format!(
        "/mspp-bytes-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    files::mount(&dir, vec![(name.to_string(), std::sync::Arc::from(data))]);
    let r = open_unguarded(&dir.join(name), opts, None);
    files::unmount(&dir);
    r
}

/// The size in bytes of what a folder or file holds, for progress.
pub fn total_bytes(path: &Path) -> u64 {
    if files::is_dir(path) {
        files::list(path)
            .map(|f| f.iter().filter_map(|p| files::len(p).ok()).sum())
            .unwrap_or(0)
    } else {
        files::len(path).unwrap_or(0)
    }
}
