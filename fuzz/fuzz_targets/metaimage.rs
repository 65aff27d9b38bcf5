//! Fuzzes the metaimage reader: every input is a `fuzz.mha` file.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = mspp::volume::formats::load_bytes("fuzz.mha", data);
});
