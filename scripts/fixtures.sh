#!/usr/bin/env bash
# Rewrites tests/fixtures/formats with the formats' own tools (scripts/fixtures.py says what and
# why), installed from PyPI into a virtual environment (target/fixtures-venv). Only needed to
# change the fixtures: the tests read the committed files. `--new` writes only the fixtures added
# last (pydicom and numpy), keeping every other file's bytes.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/fixtures-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q numpy pydicom nibabel tifffile pynrrd SimpleITK imagecodecs \
    pylibjpeg pylibjpeg-openjpeg pylibjpeg-libjpeg pyjpegls
fi
"$venv/bin/python" scripts/fixtures.py tests/fixtures/formats "$@"
