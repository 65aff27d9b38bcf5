#!/usr/bin/env bash
# Fuzzes every volume reader (fuzz/fuzz_targets) with cargo-fuzz on a nightly toolchain, each for
# SECONDS (default 300), from its corpus in fuzz/corpus/TARGET, which grows with what libFuzzer
# finds new coverage in and is then minimised (cargo fuzz cmin) so it stays small enough to commit
# and to replay in tests/hostile.rs. Crashes land in fuzz/artifacts/TARGET. Prints one line per
# target: executions, corpus size, crashes.   scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-300}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(nrrd metaimage nifti tiff dicom)
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
# No sanitizer: the readers are safe Rust; what fuzzing looks for is panics, aborts (allocation
# failures), hangs and memory blow-ups (-rss_limit_mb), and without ASan it runs several times
# more inputs a second.
flags=(-s none)
cargo +nightly fuzz build "${flags[@]}"
for t in "${targets[@]}"; do
  log="target/fuzz-$t.log"
  mkdir -p "fuzz/artifacts/$t"
  cargo +nightly fuzz run "${flags[@]}" "$t" "fuzz/corpus/$t" -- -max_total_time="$secs" \
    -rss_limit_mb=2048 -timeout=10 -max_len=65536 -print_final_stats=1 >"$log" 2>&1 || true
  cargo +nightly fuzz cmin "${flags[@]}" "$t" "fuzz/corpus/$t" >/dev/null 2>&1 || true
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  crashes=$(find "fuzz/artifacts/$t" -type f | wc -l)
  echo "$t: ${execs} executions in ${secs} s, corpus $(ls "fuzz/corpus/$t" | wc -l) files, ${crashes} crash files"
done
