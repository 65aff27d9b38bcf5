//! Fuzzes the NIfTI reader: every input is a `.nii` file, or a `.nii.gz` where it starts as a
//! gzip stream does (so the corpus grows both).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let name = if data.starts_with(&[0x1f, 0x8b]) {
        "fuzz.nii.gz"
    } else {
        "fuzz.nii"
    };
    let _ = mspp::volume::formats::load_bytes(name, data);
});
