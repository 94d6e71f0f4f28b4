#!/usr/bin/env bash
# Every benchmark: native programs in build/release/bench/, then Python benches (any bench_*.py under a
# component's bench/ folder). Each prints its own figures (p50/p99/p99.9/max). Runs in a loopback netns.
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
export TAO_BUILD_DIR="$root/build/release"
rc=0
# Benches that open no socket run in the host namespace (for a non-root caller the user namespace of netns.sh
# denies SCHED_FIFO, which the real-time lateness bench wants). Everything that talks (udp CAN, LCM) stays
# inside the netns.
no_network="bench_io_rt bench_core bench_kin bench_infer bench_can_codec"
# Anchors that a Python bench runs itself, to print them next to the figure they anchor (same run).
anchor_of_py="bench_lcm_rtt"
for b in build/release/bench/*; do
  [ -x "$b" ] || continue
  name="$(basename "$b")"
  [[ " $anchor_of_py " == *" $name "* ]] && continue
  echo "=== $name ==="
  if [[ " $no_network " == *" $name "* ]]; then "$b" || rc=1; else scripts/netns.sh "$b" || rc=1; fi
done
while IFS= read -r f; do
  echo "=== $f ==="
  scripts/netns.sh .venv/bin/python "$f" || rc=1
done < <(find . -path ./build -prune -o -path ./.venv -prune -o -path '*/bench/bench_*.py' -print | sort)
exit $rc
