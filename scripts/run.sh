#!/usr/bin/env bash
# `make run`: a full emulated episode (tools/hil_run.py) on the embedded default.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
export TAO_BUILD_DIR="$root/build/release"
exec scripts/netns.sh .venv/bin/python tools/hil_run.py "$@"
