#!/usr/bin/env bash
# Every test of the project, inside a private loopback-only network namespace:
#   1. ctest on the release build, 2. ctest on the ASan+UBSan build, 3. pytest (against the release build).
# Ends with one summary line "tests: N passed, N failed, N skipped".
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
reports="$root/build/reports"
rm -rf "$reports"; mkdir -p "$reports"
export TAO_BUILD_DIR="$root/build/release"
rc=0

echo "=== ctest: release build ==="
scripts/netns.sh ctest --test-dir build/release -j2 --output-on-failure --output-junit "$reports/ctest-release.xml" || rc=1
echo "=== ctest: ASan + UBSan build ==="
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  scripts/netns.sh ctest --test-dir build/asan -j2 --output-on-failure --output-junit "$reports/ctest-asan.xml" || rc=1
echo "=== pytest ==="
# -P: the packages come from the venv's editable install, not from the working directory
scripts/netns.sh .venv/bin/python -P -m pytest -ra --junitxml="$reports/pytest.xml"
prc=$?
# pytest exit 5 = no tests collected: not a failure of the code, but said aloud in the summary.
if [ $prc -ne 0 ] && [ $prc -ne 5 ]; then rc=1; fi

.venv/bin/python scripts/junit_summary.py "$reports" || rc=1
exit $rc
