#!/usr/bin/env bash
# Fuzzes every volume reader (fuzz/fuzz_targets) with cargo-fuzz on a nightly toolchain, each for
# SECONDS (default 300). libFuzzer grows its corpus in target/fuzz-corpus/TARGET (kept out of git,
# minimised with cargo fuzz cmin after each run) from the committed seeds in fuzz/corpus/TARGET;
# the smallest KEEP (default 80) of what it found are copied beside the seeds, so
# tests/hostile.rs replays them in CI without a large corpus in the repository. Crashes land in
# fuzz/artifacts/TARGET. Prints one line per target: executions, corpus size, crash files.
#   scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-300}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(nrrd metaimage nifti tiff dicom)
keep="${KEEP:-80}"
# RSS_MB: libFuzzer's memory limit. 2 GB lets a small input expand legitimately (a gzip stream
# to its declared size); 300 finds the inputs that make a parser allocate for what they only
# declare (docs/results.md: the DICOM runs).
rss="${RSS_MB:-2048}"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
# No sanitizer: the readers are safe Rust; what fuzzing looks for is panics, aborts (allocation
# failures), hangs and memory blow-ups (-rss_limit_mb), and without ASan it runs several times
# more inputs a second. -O: debug assertions and overflow checks only where fuzz/Cargo.toml puts
# them (our code; see there why not in the dependencies).
flags=(-s none -O)
cargo +nightly fuzz build "${flags[@]}"
for t in "${targets[@]}"; do
  log="target/fuzz-$t.log"
  grown="target/fuzz-corpus/$t"
  mkdir -p "fuzz/artifacts/$t" "$grown"
  cargo +nightly fuzz run "${flags[@]}" "$t" "$grown" "fuzz/corpus/$t" -- \
    -max_total_time="$secs" -rss_limit_mb="$rss" -timeout=10 -max_len=65536 \
    -print_final_stats=1 >"$log" 2>&1 || true
  cargo +nightly fuzz cmin "${flags[@]}" "$t" "$grown" >/dev/null 2>&1 || true
  # What libFuzzer found, the smallest first, beside the seeds (named by their SHA-1).
  find "fuzz/corpus/$t" -regextype posix-extended -regex '.*/[0-9a-f]{40}' -delete
  mapfile -t small < <(ls -S -r "$grown" | head -n "$keep")
  for f in "${small[@]}"; do cp "$grown/$f" "fuzz/corpus/$t/"; done
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  crashes=$(find "fuzz/artifacts/$t" -type f | wc -l)
  echo "$t: ${execs} executions in ${secs} s, corpus $(ls "$grown" | wc -l) files" \
    "($(ls "fuzz/corpus/$t" | wc -l) committed), ${crashes} crash files"
done
