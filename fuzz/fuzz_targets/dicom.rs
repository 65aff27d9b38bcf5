//! Fuzzes the dicom reader: every input is a `fuzz.dcm` file.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = mspp::volume::formats::load_bytes("fuzz.dcm", data);
});
