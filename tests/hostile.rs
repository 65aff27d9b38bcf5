//! Hostile volume files (issue 12): the fuzz corpus (`fuzz/corpus`, seeds and what the fuzz
//! targets found worth keeping) replayed on stable Rust, with a fixed number of seeded random
//! mutations of each file; and hand-made hostile files (sizes past the limits, a gzip bomb,
//! truncations, corrupt streams) that must each get one error line. The readers run without
//! the panic guard here, so a panic is a failure, not an error line. A counting allocator
//! measures what a reader allocates before it refuses a file that declares too much.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};

use mspp::volume::formats::{self, load_bytes, load_bytes_with, LoadOptions};
use mspp::Volume;

fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus")
}

/// The file name each fuzz target gives its inputs (fuzz/fuzz_targets/*.rs).
fn target_name(target: &str, data: &[u8]) -> &'static str {
    match target {
        "nrrd" => "fuzz.nrrd",
        "metaimage" => "fuzz.mha",
        "nifti" if data.starts_with(&[0x1f, 0x8b]) => "fuzz.nii.gz",
        "nifti" => "fuzz.nii",
        "tiff" => "fuzz.tif",
        "dicom" => "fuzz.dcm",
        t => panic!("no fuzz target {t}"),
    }
}

/// A loaded volume is whole and finite; an error is one line that says something.
fn check(what: &str, r: mspp::Result<Volume>) -> bool {
    match r {
        Ok(v) => {
            let n: u64 = v.dims.iter().map(|&d| d as u64).product();
            assert_eq!(v.values.len() as u64, n, "{what}: dims and values disagree");
            assert!(
                v.values.iter().all(|x| x.is_finite()),
                "{what}: non-finite values"
            );
            assert!(v.range.0 < v.range.1, "{what}: empty range {:?}", v.range);
            true
        }
        Err(e) => {
            let e = e.to_string();
            assert!(!e.is_empty() && !e.contains('\n'), "{what}: error {e:?}");
            false
        }
    }
}

/// xorshift64*: deterministic mutations, the same in every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Numbers a hostile header says.
const NASTY: &[&str] = &[
    "0",
    "-1",
    "-2147483648",
    "4294967296",
    "99999999999999999999",
    "1e308",
    "nan",
    "inf",
    "65535",
];

fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut d = seed.to_vec();
    for _ in 0..1 + rng.below(3) {
        let len = d.len().max(1);
        match rng.below(6) {
            0 => d.truncate(rng.below(len)),
            1 => {
                for _ in 0..1 + rng.below(8) {
                    if !d.is_empty() {
                        let i = rng.below(d.len());
                        d[i] ^= 1 << rng.below(8);
                    }
                }
            }
            2 => {
                // A length or size field: all ones, or the sign bit.
                if d.len() >= 4 {
                    let i = rng.below(d.len() - 3);
                    let v: [u8; 4] = if rng.below(2) == 0 {
                        [0xff; 4]
                    } else {
                        [0, 0, 0, 0x80]
                    };
                    d[i..i + 4].copy_from_slice(&v);
                }
            }
            3 => {
                // A number in a text header replaced.
                let digits: Vec<usize> = (0..d.len().min(4096))
                    .filter(|&i| d[i].is_ascii_digit() && (i == 0 || !d[i - 1].is_ascii_digit()))
                    .collect();
                if !digits.is_empty() {
                    let i = digits[rng.below(digits.len())];
                    let end = (i..d.len())
                        .find(|&j| !d[j].is_ascii_digit())
                        .unwrap_or(d.len());
                    let n = NASTY[rng.below(NASTY.len())].as_bytes();
                    d.splice(i..end, n.iter().copied());
                }
            }
            4 => {
                let i = rng.below(len);
                let n = rng.below(64).min(d.len().saturating_sub(i));
                d.drain(i..i + n);
            }
            _ => {
                let i = rng.below(len).min(d.len());
                let junk: Vec<u8> = (0..1 + rng.below(32)).map(|_| rng.next() as u8).collect();
                d.splice(i..i, junk);
            }
        }
    }
    d
}

/// Mutations per seed: ~30 seeds x 250 loads take a few seconds in a release build.
const MUTATIONS: usize = 250;

#[test]
fn the_fuzz_corpus_and_its_mutations_load_or_fail_cleanly() {
    let (mut seeds, mut found, mut runs) = (0, 0, 0);
    for target in ["nrrd", "metaimage", "nifti", "tiff", "dicom"] {
        let dir = corpus().join(target);
        let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for (k, path) in entries.iter().enumerate() {
            let data = std::fs::read(path).unwrap();
            let name = path.file_name().unwrap().to_string_lossy();
            let what = format!("{target}/{name}");
            runs += 1;
            let ok = check(&what, load_bytes(target_name(target, &data), &data));
            // libFuzzer names what it keeps by its SHA-1: those are replayed once. The seeds
            // (named for their fixture) are valid files, and each is mutated.
            if name.len() == 40 && name.chars().all(|c| c.is_ascii_hexdigit()) {
                found += 1;
                continue;
            }
            seeds += 1;
            // A reader that refused everything would pass the mutations.
            assert!(ok, "{what}: a seed must load");
            let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ ((k as u64 + 1) * 0x1000_0001));
            for m in 0..MUTATIONS {
                let d = mutate(&data, &mut rng);
                check(
                    &format!("{what} mutation {m}"),
                    load_bytes(target_name(target, &d), &d),
                );
                runs += 1;
                // A slab of it too (a rank of a distributed render reads only that), every
                // tenth mutation: the first of one slab, and the second of two.
                if m % 10 == 0 {
                    for part in [(0, 1), (1, 2)] {
                        let opts = LoadOptions {
                            part: Some(part),
                            ..LoadOptions::default()
                        };
                        check(
                            &format!("{what} mutation {m}, slab {part:?}"),
                            load_bytes_with(target_name(target, &d), &d, &opts),
                        );
                        runs += 1;
                    }
                }
            }
        }
    }
    assert!(seeds >= 25, "{seeds} seeds");
    let files = seeds + found;
    eprintln!(
        "{files} corpus files ({seeds} seeds, each mutated), {runs} loads in all; {} \
         third-party decoder panics turned into errors",
        mspp::volume::formats::guard::caught()
    );
}

fn one_error(what: &str, name: &str, data: &[u8], want: &str) {
    let e = match load_bytes(name, data) {
        Ok(v) => panic!("{what}: loaded {:?}", v.dims),
        Err(e) => e.to_string(),
    };
    assert!(!e.contains('\n'), "{what}: {e:?}");
    assert!(e.contains(want), "{what}: {e:?} lacks {want:?}");
}

fn nrrd(fields: &str, data: &[u8]) -> Vec<u8> {
    let mut v = format!("NRRD0004\n{fields}\n\n").into_bytes();
    v.extend_from_slice(data);
    v
}

fn gzip(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

/// The system allocator, counting each thread's heap bytes in use and their peak: libtest runs
/// tests on parallel threads, and a count per thread sees its own test's allocations alone.
struct Counting;

thread_local! {
    // Signed: a thread may free what another allocated, and its count then goes below where it
    // started, never above.
    static LIVE: Cell<i64> = const { Cell::new(0) };
    static PEAK: Cell<i64> = const { Cell::new(0) };
}

fn count(bytes: i64) {
    let _ = LIVE.try_with(|live| {
        let now = live.get() + bytes;
        live.set(now);
        let _ = PEAK.try_with(|peak| peak.set(peak.get().max(now)));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            count(layout.size() as i64);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            count(layout.size() as i64);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        count(-(layout.size() as i64));
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            count(new_size as i64 - layout.size() as i64);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// What `f` returns, and the most heap this thread held at once while it ran beyond what it
/// held before.
fn peak_during<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let start = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(start));
    let r = f();
    (r, (PEAK.with(Cell::get) - start).max(0) as u64)
}

/// The most a reader may allocate before refusing a file that declares more than a volume may
/// hold: 16 MiB. Before its size checks a reader holds the file's header alone (a text header
/// is read up to 1 MiB and a byte, a NIfTI header is 540 bytes, a DICOM file's elements are
/// what its few kB hold) and the error; what the files below declare is 4 GiB and more, and a
/// stream read reserves up to 64 MiB ahead of its data, so a check that moved after the read
/// (or a reservation sized by the header) passes the bound.
const BEFORE_REFUSING: u64 = 16 << 20;

fn refused_before_allocating(what: &str, name: &str, data: &[u8], want: &str) {
    let (r, peak) = peak_during(|| load_bytes(name, data));
    let e = match r {
        Ok(v) => panic!("{what}: loaded {:?}", v.dims),
        Err(e) => e.to_string(),
    };
    eprintln!("{what}: {peak} bytes at most before its error");
    assert!(
        peak < BEFORE_REFUSING,
        "{what}: {peak} bytes allocated before its error {e:?}"
    );
    assert!(!e.contains('\n'), "{what}: {e:?}");
    assert!(e.contains(want), "{what}: {e:?} lacks {want:?}");
}

/// A NIfTI-1 file (its 348-byte header, 4 bytes of extension flag, 16 bytes of data) that
/// declares `dims` of `datatype`.
fn nifti(dims: [i16; 3], datatype: i16) -> Vec<u8> {
    let mut h = vec![0u8; 368];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (i, d) in [3, dims[0], dims[1], dims[2], 1, 1, 1, 1]
        .iter()
        .enumerate()
    {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&datatype.to_le_bytes());
    for i in 0..4 {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&1f32.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[344..348].copy_from_slice(b"n+1\0");
    h
}

/// A fixture's DICOM slice with its Rows and Columns (explicit VR little endian US elements)
/// set to 65535: 65535x65535 16-bit pixels, 8 GiB, in a file of a few kB.
fn huge_dicom() -> Vec<u8> {
    let fx = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats");
    let mut d = std::fs::read(fx.join("dcm_ct_signed/IMG0000")).unwrap();
    for elem in [0x10u8, 0x11] {
        let tag = [0x28, 0x00, elem, 0x00, b'U', b'S', 0x02, 0x00];
        let at = d
            .windows(8)
            .position(|w| w == tag)
            .expect("the fixture has Rows and Columns");
        d[at + 8..at + 10].copy_from_slice(&[0xff, 0xff]);
    }
    d
}

/// A one-page TIFF declaring a 65536x65536 page (4 GiB of 8-bit pixels) in 200 bytes.
fn huge_tiff() -> Vec<u8> {
    let side = 65536u32;
    let mut t = b"II*\0".to_vec();
    t.extend_from_slice(&8u32.to_le_bytes());
    let entries: [(u16, u16, u32); 8] = [
        (256, 4, side), // ImageWidth
        (257, 4, side), // ImageLength
        (258, 3, 8),    // BitsPerSample
        (259, 3, 1),    // Compression: none
        (262, 3, 1),    // PhotometricInterpretation: black is zero
        (273, 4, 200),  // StripOffsets
        (278, 4, side), // RowsPerStrip
        (279, 4, 16),   // StripByteCounts
    ];
    t.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, kind, value) in entries {
        t.extend_from_slice(&tag.to_le_bytes());
        t.extend_from_slice(&kind.to_le_bytes());
        t.extend_from_slice(&1u32.to_le_bytes());
        t.extend_from_slice(&value.to_le_bytes());
    }
    t.extend_from_slice(&0u32.to_le_bytes());
    t.resize(216, 0);
    t
}

#[test]
fn declared_sizes_are_checked_before_anything_is_allocated() {
    let big = "type: uint16\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\nendian: big";
    refused_before_allocating("NRRD of 2 PB", "a.nrrd", &nrrd(big, &[0; 16]), "2^32");
    let over =
        "type: double\ndimension: 3\nsizes: 4294967295 4294967295 4294967295\nencoding: gzip\nendian: little";
    let small = gzip(&[0; 64]);
    refused_before_allocating(
        "NRRD past u64",
        "a.nrrd",
        &nrrd(over, &small),
        "2^32 samples",
    );
    let voxels = "type: uint8\ndimension: 3\nsizes: 2048 1024 1024\nencoding: gzip";
    refused_before_allocating(
        "NRRD of 2^31 voxels",
        "a.nrrd",
        &nrrd(voxels, &small),
        "too large",
    );
    let bytes = "type: double\ndimension: 3\nsizes: 1024 1024 1024\nencoding: gzip\nendian: little";
    refused_before_allocating(
        "NRRD of 8 GiB (2^30 doubles)",
        "a.nrrd",
        &nrrd(bytes, &small),
        "over the 4294967296 a volume may",
    );
    let mha = b"NDims = 3\nDimSize = 60000 60000 60000\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n\0\0\0\0";
    refused_before_allocating("MetaImage of 864 TB", "a.mha", mha, "too large");
    let mha = b"NDims = 3\nDimSize = 1024 1024 1024\nElementType = MET_DOUBLE\nCompressedData = True\nElementDataFile = LOCAL\nx\x9c\x03\0\0\0\0\x01";
    refused_before_allocating("MetaImage of 8 GiB", "a.mha", mha, "over the");
    let n = nifti([2048, 1024, 1024], 2);
    refused_before_allocating("NIfTI of 2^31 voxels", "a.nii", &n, "too large");
    let n = nifti([1024, 1024, 1024], 64);
    refused_before_allocating("NIfTI of 8 GiB", "a.nii", &n, "over the");
    refused_before_allocating(
        "DICOM of 65535x65535 pixels",
        "a.dcm",
        &huge_dicom(),
        "declares 65535x65535x1 pixels of 16 bits",
    );
    refused_before_allocating("TIFF of a 4 GiB page", "a.tif", &huge_tiff(), "passes");
    // Uncompressed: the file must hold what the header says.
    let short = "type: float\ndimension: 3\nsizes: 64 64 64\nencoding: raw\nendian: little";
    one_error(
        "short raw NRRD",
        "a.nrrd",
        &nrrd(short, &[0; 1000]),
        "the header declares 1048576",
    );
    let zero = "type: uint8\ndimension: 3\nsizes: 0 4 4\nencoding: raw";
    one_error(
        "NRRD of size 0",
        "a.nrrd",
        &nrrd(zero, &[]),
        "do not give 3 axes of at least 1",
    );
}

/// A gzip bomb: 200 MB of zeros in a ~200 kB stream under a header declaring 64^3 bytes. The
/// reader stops at the declared size (it neither inflates the rest nor keeps it).
#[test]
fn a_gzip_bomb_stops_at_the_declared_size() {
    let zeros = vec![0u8; 200 << 20];
    let bomb = gzip(&zeros);
    drop(zeros);
    let hdr = "type: uint8\ndimension: 3\nsizes: 64 64 64\nencoding: gzip";
    let v = load_bytes("bomb.nrrd", &nrrd(hdr, &bomb)).expect("the declared part loads");
    assert_eq!(v.dims, [64, 64, 64]);
    assert_eq!(v.values.len(), 64 * 64 * 64);
}

/// Truncated at every tenth of its length, each shared format's fixture gets one error line.
#[test]
fn truncated_files_get_one_error_line() {
    let fx = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats");
    let files = [
        "nrrd_i16_big_gzip.nrrd",
        "nrrd_u32_bzip2.nrrd",
        "nrrd_f64_ascii.nrrd",
        "mha_i16_zlib.mha",
        "mha_f64.mha",
        "nii_f32.nii",
        "nii_i16_slope.nii.gz",
        "nii2_f64_be.nii",
        "tif_u16_lzw.tif",
        "tif_i32.tif",
        "dcm_enhanced_ct.dcm",
        "dcm_ct_rle/IMG0000",
        "dcm_ct_j2k/IMG0000",
        "dcm_ct_jpeg_lossless/IMG0000",
        "dcm_mr_deflate/IMG0000",
        "dcm_rtdose/dose.dcm",
        "dcm_ct_int32/IMG0000",
        "dcm_double_be/IMG0000",
    ];
    for f in files {
        let data = std::fs::read(fx.join(f)).unwrap();
        let name = match Path::new(f).extension().and_then(|e| e.to_str()) {
            Some("gz") => "t.nii.gz".to_string(),
            Some(e) => format!("t.{e}"),
            None => "t.dcm".to_string(),
        };
        for tenth in 0..10 {
            let cut = data.len() * tenth / 10;
            let what = format!("{f} cut at {cut} of {}", data.len());
            let r = load_bytes(&name, &data[..cut]);
            assert!(!check(&what, r), "{what}: loaded");
        }
    }
}

#[test]
fn a_missing_or_unreadable_file_is_one_error_line() {
    let e = formats::open(Path::new("/nonexistent/x.nrrd"), &Default::default(), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/x.nrrd") && !e.contains('\n'),
        "{e}"
    );
}

/// What the fuzz targets found, kept as `fuzz/regressions/TARGET-what.EXT`: each loads or fails
/// with one error line (nifti-dims-overflow: dims past the third whose product overflowed i64;
/// nifti-dims-product-overflow: three u32 dims whose product overflowed u64 in check_dims;
/// dicom-od-length-not-whole: an OD element of 198 bytes, whose last 6 dicom-parser read as a
/// header declaring 2 GB, 2 GB of memory for a 1 kB file; dicom-j2k-declares-huge-image: a J2K
/// codestream of 11x134217737 in an 11x9 series, 9 GB and 30 s in openjp2;
/// dicom-meta-group-length: a meta element of another group inside the group length, where
/// dicom-object starts the deflated data set elsewhere than a walk stopping at group 2 did;
/// dicom-item-ends-inside-a-header: an item one byte longer than its element, where the parser
/// reads a header across the item's end declaring 318 MB; dicom-item-outside-a-sequence: pixel
/// data of length 0 followed by its fragments, whose delimiter the parser read as a 1.3 GB element).
#[test]
fn fuzz_findings_stay_fixed() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let target = name.split('-').next().unwrap();
        let data = std::fs::read(&path).unwrap();
        check(&name, load_bytes(target_name(target, &data), &data));
        n += 1;
    }
    assert!(n >= 1);
}
