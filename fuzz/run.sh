#!/usr/bin/env bash
# Fuzz campaigns over the libFuzzer build (fuzz/README.md).
#   fuzz/run.sh campaign BUILD_DIR [TARGET...]   each target FUZZ_SECONDS (default 120) from the committed corpus;
#                                                 prints runs, runs/s, edges (cov), crashes; exit 1 on a crash
#   fuzz/run.sh merge BUILD_DIR [TARGET...]      add the fewest of the last campaign's inputs that cover its new
#                                                 edges to fuzz/corpus
# Crash, leak, timeout and out-of-memory inputs are written to fuzz/crashes/<target>/ (reproducers: the ctest
# fuzz_corpus_<target> replays them in every `make test` from then on, so commit them with the fix).
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
mode=${1:?campaign or merge}; build=${2:?build dir}; shift 2
all=(can_frames can_udp weights config scene lcm_chunk)
targets=("$@"); [ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")
seconds=${FUZZ_SECONDS:-120}
campaign="$build/campaign"

# Inputs a target may grow to: a few frames / datagrams, micro weight files, config and scene text, a 64-frame chunk.
max_len() {
  case $1 in
    can_frames|can_udp) echo 2048 ;; weights) echo 32768 ;; config) echo 8192 ;; scene) echo 4096 ;; lcm_chunk) echo 8192 ;;
    *) echo 4096 ;;
  esac
}

stat() { grep -h "^stat::$1:" "${@:2}" 2>/dev/null | awk '{s += $2} END {print s + 0}'; }

run_campaign() {
  local t=$1 bin="$build/fuzz/fuzz_$1" work="$campaign/$1" crashes="$root/fuzz/crashes/$1"
  [ -x "$bin" ] || { echo "fuzz: $bin not built" >&2; return 2; }
  rm -rf "$work"; mkdir -p "$work/corpus" "$crashes"
  local before; before=$(ls "$crashes" | wc -l)
  local start=$SECONDS left=$seconds i=0 TIMEFORMAT='%U %S'  # user, system CPU seconds of each run
  # libFuzzer stops at the first crash: start it again (same corpus, new seed) until the time is spent.
  while [ "$left" -gt 0 ]; do
    i=$((i + 1))
    { time "$bin" -max_total_time="$left" -seed="$i" -max_len="$(max_len "$t")" -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 -artifact_prefix="$crashes/" "$work/corpus" "$root/fuzz/corpus/$t" > "$work/log.$i" 2>&1
    } 2>> "$work/cpu"
    left=$((seconds - (SECONDS - start)))
  done
  local logs=("$work"/log.*)
  local runs; runs=$(stat number_of_executed_units "${logs[@]}")
  [ "$runs" -eq 0 ] && runs=$(grep -h -o "^#[0-9]*" "${logs[@]}" | tr -d '#' | sort -n | tail -1)
  local cov0 cov ft corp
  cov0=$(grep -h -m1 "INITED" "$work/log.1" | sed -E 's/.*cov: ([0-9]+).*/\1/')
  cov=$(grep -h -o "cov: [0-9]*" "${logs[@]}" | awk '{if ($2 > m) m = $2} END {print m + 0}')
  ft=$(grep -h -o "ft: [0-9]*" "${logs[@]}" | awk '{if ($2 > m) m = $2} END {print m + 0}')
  corp=$(ls "$work/corpus" | wc -l)
  local found=$(( $(ls "$crashes" | wc -l) - before ))
  local wall=$((SECONDS - start)) cpu
  cpu=$(awk '{s += $1 + $2} END {printf "%.1f", s}' "$work/cpu")
  printf "%-11s %5ds %12d %9d %10d %8s -> %-6s %7d %7d %8d\n" "$t" "$wall" "$runs" "$((runs / (wall > 0 ? wall : 1)))" \
    "$(awk -v r="$runs" -v c="$cpu" 'BEGIN {print (c > 0) ? int(r / c) : 0}')" "${cov0:-?}" "$cov" "$ft" "$corp" "$found"
  [ "$found" -eq 0 ]
}

case $mode in
  campaign)
    echo "fuzz: ${#targets[@]} target(s), ${seconds} s each, $(nproc) cores; work dirs under $campaign"
    # runs/s by the clock, and per second of CPU the fuzzer got (they differ on a shared machine)
    printf "%-11s %6s %12s %9s %10s %18s %7s %7s %8s\n" target time runs runs/s runs/cpu-s "cov seeds -> end" ft \
      "+corpus" crashes
    rc=0
    for t in "${targets[@]}"; do run_campaign "$t" || rc=1; done
    if [ $rc -ne 0 ]; then
      echo "fuzz: crashes saved under fuzz/crashes/ (reproduce: $build/fuzz/fuzz_<target> <file>):"
      git -C "$root" status --porcelain --untracked-files=all fuzz/crashes | sed 's/^/  /'
    fi
    exit $rc ;;
  merge)
    for t in "${targets[@]}"; do
      bin="$build/fuzz/fuzz_$t"; tmp="$campaign/$t/merged"
      rm -rf "$tmp"; mkdir -p "$tmp"; cp "$root/fuzz/corpus/$t"/* "$tmp/"
      # Keeps what the first directory holds and adds a greedy smallest set of inputs covering the new edges
      # (edges only, not hit counts: a committed corpus small enough to replay in every make test).
      "$bin" -set_cover_merge=1 -use_counters=0 -max_len="$(max_len "$t")" -rss_limit_mb=2048 "$tmp" \
        "$campaign/$t/corpus" > "$campaign/$t/merge.log" 2>&1 ||
        { echo "fuzz: merge of $t failed, see $campaign/$t/merge.log" >&2; exit 1; }
      n=$(( $(ls "$tmp" | wc -l) - $(ls "$root/fuzz/corpus/$t" | wc -l) ))
      cp -n "$tmp"/* "$root/fuzz/corpus/$t/"
      echo "fuzz: $t: +$n inputs into fuzz/corpus/$t ($(du -sh "$root/fuzz/corpus/$t" | cut -f1))"
    done ;;
  *) echo "usage: $0 campaign|merge BUILD_DIR [TARGET...]" >&2; exit 2 ;;
esac
