#!/usr/bin/env bash
# The test command of the README: sets up a Vulkan driver if none exists (and Open MPI, and
# Chromium), builds the web page (scripts/web.sh build), then runs every test, the distributed
# renderer's under mpirun and the page's in headless Chromium included (release build: the CPU
# ground truth is float64 work). GPU tests prefer a CPU adapter.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --window --mpi --web
echo "test.sh: set up in ${SECONDS}s" >&2
bash scripts/web.sh build
echo "test.sh: the web page built by ${SECONDS}s" >&2
# mpirun refuses root unless told (CI runs as root); the tests pass --oversubscribe themselves.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# lavapipe warns on every start without a runtime dir.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
exec cargo test --release --features mpi "$@"
