//! Where the readers' bytes come from: the file system, or files held in memory under a folder
//! of their own ([`mount`]). A web page has no file system: the files a person picks or drops,
//! or the page fetches, are mounted and then read by the same readers through the same paths
//! (a DICOM series as a folder of files, a `.mhd` beside its `.raw`). The desktop mounts only
//! what [`crate::volume::formats::load_bytes`] is given.

use std::collections::BTreeMap;
use std::io::{Cursor, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Mounted files by their full path.
static MOUNTED: Mutex<BTreeMap<PathBuf, Arc<[u8]>>> = Mutex::new(BTreeMap::new());

/// Puts `files` (name, bytes) in memory in the folder `dir`, replacing what was there; readers
/// then open `dir/name` (or `dir`, a DICOM series) as they would on disk.
pub fn mount(dir: &Path, files: Vec<(String, Arc<[u8]>)>) {
    let mut m = MOUNTED.lock().unwrap_or_else(|e| e.into_inner());
    m.retain(|p, _| p.parent() != Some(dir));
    for (name, bytes) in files {
        m.insert(dir.join(name), bytes);
    }
}

/// Forgets the files mounted in `dir`.
pub fn unmount(dir: &Path) {
    let mut m = MOUNTED.lock().unwrap_or_else(|e| e.into_inner());
    m.retain(|p, _| p.parent() != Some(dir));
}

fn mounted(path: &Path) -> Option<Arc<[u8]>> {
    let m = MOUNTED.lock().unwrap_or_else(|e| e.into_inner());
    m.get(path).cloned()
}

/// Whether `path` is a mounted folder (holds a mounted file).
fn mounted_dir(path: &Path) -> bool {
    let m = MOUNTED.lock().unwrap_or_else(|e| e.into_inner());
    m.keys().any(|p| p.parent() == Some(path))
}

/// The mounted files a reader of `path` may open: those in its folder (or in `path`, a mounted
/// folder), with their full paths (what a web page's loader worker is sent).
pub fn mounted_beside(path: &Path) -> Vec<(PathBuf, Arc<[u8]>)> {
    let dir = if mounted_dir(path) {
        path
    } else {
        path.parent().unwrap_or(path)
    };
    let m = MOUNTED.lock().unwrap_or_else(|e| e.into_inner());
    m.iter()
        .filter(|(p, _)| p.parent() == Some(dir))
        .map(|(p, b)| (p.clone(), b.clone()))
        .collect()
}

/// Mounts files at their full paths (a worker's copy of what its page mounted).
pub fn mount_at(files: Vec<(PathBuf, Arc<[u8]>)>) {
    let mut m = MOUNTED.lock().unwrap_or_else(|e| e.into_inner());
    m.extend(files);
}

/// A file a reader reads: on disk or in memory.
pub enum File {
    Disk(std::fs::File),
    Memory(Cursor<Arc<[u8]>>),
}

impl File {
    pub fn size(&self) -> std::io::Result<u64> {
        match self {
            File::Disk(f) => f.metadata().map(|m| m.len()),
            File::Memory(c) => Ok(c.get_ref().len() as u64),
        }
    }

    /// Whether its bytes are in memory (readers that open paths themselves read them instead).
    pub fn in_memory(&self) -> bool {
        matches!(self, File::Memory(_))
    }
}

impl Read for File {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            File::Disk(f) => f.read(buf),
            File::Memory(c) => c.read(buf),
        }
    }
}

impl Seek for File {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        match self {
            File::Disk(f) => f.seek(pos),
            File::Memory(c) => c.seek(pos),
        }
    }
}

pub fn open(path: &Path) -> std::io::Result<File> {
    match mounted(path) {
        Some(b) => Ok(File::Memory(Cursor::new(b))),
        None => std::fs::File::open(path).map(File::Disk),
    }
}

/// A text file's contents (a TF or a session the page fetched, or one on disk).
pub fn read_to_string(path: &Path) -> std::io::Result<String> {
    let mut s = String::new();
    open(path)?.read_to_string(&mut s)?;
    Ok(s)
}

/// The file's size in bytes.
pub fn len(path: &Path) -> std::io::Result<u64> {
    match mounted(path) {
        Some(b) => Ok(b.len() as u64),
        None => std::fs::metadata(path).map(|m| m.len()),
    }
}

pub fn is_dir(path: &Path) -> bool {
    mounted_dir(path) || path.is_dir()
}

pub fn is_file(path: &Path) -> bool {
    mounted(path).is_some() || path.is_file()
}

pub fn exists(path: &Path) -> bool {
    is_file(path) || is_dir(path)
}

/// The files (not folders) in folder `dir`, in no particular order.
pub fn list(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    if mounted_dir(dir) {
        let m = MOUNTED.lock().unwrap_or_else(|e| e.into_inner());
        return Ok(m
            .keys()
            .filter(|p| p.parent() == Some(dir))
            .cloned()
            .collect());
    }
    Ok(std::fs::read_dir(dir)?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mounted_files_read_like_files_on_disk() {
        let dir = Path::new("/mspp-mounted-test");
        mount(
            dir,
            vec![
                ("a.raw".into(), Arc::from(&b"abcdef"[..])),
                ("b.raw".into(), Arc::from(&b"xy"[..])),
            ],
        );
        let mut f = open(&dir.join("a.raw")).unwrap();
        f.seek(SeekFrom::Start(2)).unwrap();
        let mut s = String::new();
        f.read_to_string(&mut s).unwrap();
        assert_eq!(s, "cdef");
        assert_eq!(len(&dir.join("b.raw")).unwrap(), 2);
        assert!(is_dir(dir) && is_file(&dir.join("a.raw")) && !is_file(dir));
        let mut names = list(dir).unwrap();
        names.sort();
        assert_eq!(names, [dir.join("a.raw"), dir.join("b.raw")]);
        unmount(dir);
        assert!(!exists(&dir.join("a.raw")) && open(&dir.join("a.raw")).is_err());
    }
}
