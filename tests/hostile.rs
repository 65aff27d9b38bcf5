//! Hostile volume files (issue 12): the fuzz corpus (`fuzz/corpus`, seeds and what the fuzz
//! targets found worth keeping) replayed on stable Rust, with a fixed number of seeded random
//! mutations of each file; and hand-made hostile files (sizes past the limits, a gzip bomb,
//! truncations, corrupt streams) that must each get one error line. The readers run without
//! the panic guard here, so a panic is a failure, not an error line.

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
        mspp::guard::caught()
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

#[test]
fn declared_sizes_are_checked_before_anything_is_allocated() {
    let big = "type: uint16\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\nendian: big";
    one_error("NRRD of 2 PB", "a.nrrd", &nrrd(big, &[0; 16]), "2^32");
    let over =
        "type: double\ndimension: 3\nsizes: 4294967295 4294967295 4294967295\nencoding: gzip";
    one_error("NRRD past u64", "a.nrrd", &nrrd(over, &gzip(&[0; 64])), "");
    // Uncompressed: the file must hold what the header says.
    let short = "type: float\ndimension: 3\nsizes: 64 64 64\nencoding: raw\nendian: little";
    one_error("short raw NRRD", "a.nrrd", &nrrd(short, &[0; 1000]), "");
    let zero = "type: uint8\ndimension: 3\nsizes: 0 4 4\nencoding: raw";
    one_error("NRRD of size 0", "a.nrrd", &nrrd(zero, &[]), "");
    let mha = b"NDims = 3\nDimSize = 60000 60000 60000\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n\0\0\0\0";
    one_error("MetaImage of 864 TB", "a.mha", mha, "too large");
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
