/* Real-time loop wake-up lateness against cyclictest, side by side in one run (issue 21).
 *
 * The firmware's clock (io_rt: absolute deadlines, io_rt_setup: SCHED_FIFO 80 + mlockall + 0 us PM QoS +
 * 1 ns timer slack) runs the bare 1 kHz loop; `cyclictest -m -p 80 -i 1000` (rt-tests) is the anchor. The two
 * alternate in blocks of TAO_BENCH_BLOCK_S (10 s) until each has run TAO_BENCH_SECONDS (60 s), so a change of
 * the machine's load hits both alike. A third row, shorter, is the firmware's clock with the PM QoS request
 * dropped (what the loop had before issue 21): the cause of most of the gap on a VM whose idle vCPU halts.
 * Both histograms have 1 us bins (cyclictest -h truncates to us, as io_late_hist does), quantiles alike.
 * Targets: p50 and p99 within 1.2x of cyclictest's; missed deadlines counted, and no cycle ever runs for a
 * deadline more than a period old (no catch-up burst). The machine's load is printed with the figures. */
#define _GNU_SOURCE
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tao/io_rt.h"

static io_late_hist_t h_fw, h_ct, h_noqos;

typedef struct {
  long cycles;
  int64_t missed, overruns;
  int64_t served_late_max_ns; /* lateness against the deadline the cycle ran for (after skipping) */
} loop_stats_t;

static void run_loop(double seconds, io_late_hist_t *h, loop_stats_t *st) {
  io_rt_clock_t c;
  io_rt_clock_start(&c, 1000000);
  const long n = (long)(seconds * 1000.0);
  for (long i = 0; i < n; ++i) {
    io_late_hist_add(h, io_rt_clock_wait(&c));
    const int64_t served = io_now_ns() - (c.next_ns - c.period_ns);
    if (served > st->served_late_max_ns) st->served_late_max_ns = served;
    io_rt_clock_done(&c);
  }
  st->cycles += n;
  st->missed += c.missed_cycles;
  st->overruns += c.overruns;
}

/* One cyclictest block into h; 0, or -1 when cyclictest is not there or printed no histogram. */
static int run_cyclictest(double seconds, io_late_hist_t *h, long *cycles) {
  char cmd[256];
  snprintf(cmd, sizeof cmd, "cyclictest -m -p 80 -i 1000 -D %.0f -q -h %d 2>/dev/null", seconds, IO_LATE_BINS - 1);
  FILE *p = popen(cmd, "r");
  if (!p) return -1;
  char line[512];
  long bin, count, seen = 0;
  int64_t max_us = -1;
  int rest_of_line = 0; /* a long line ("# Histogram Overflow at cycle number: ...") comes in pieces */
  while (fgets(line, sizeof line, p)) {
    const int piece = rest_of_line;
    rest_of_line = strchr(line, '\n') == NULL;
    if (piece) continue;
    if (sscanf(line, "%ld %ld", &bin, &count) == 2 && line[0] != '#') {
      if (bin >= 0 && bin < IO_LATE_BINS - 1 && count > 0) {
        h->bins[bin] += (uint64_t)count;
        h->count += (uint64_t)count;
        seen += count;
      }
    } else if (sscanf(line, "# Max Latencies: %ld", &count) == 1) {
      max_us = count;
    } else if (sscanf(line, "# Histogram Overflows: %ld", &count) == 1 && count > 0) {
      h->bins[IO_LATE_BINS - 1] += (uint64_t)count; /* beyond 10 ms: the overflow bin, as io_late_hist */
      h->count += (uint64_t)count;
      seen += count;
    }
  }
  int rc = pclose(p);
  if (rc != 0 || seen == 0 || max_us < 0) return -1;
  if (max_us * 1000 > h->max_ns) h->max_ns = max_us * 1000;
  *cycles += seen;
  return 0;
}

static void load(char *out, size_t n) {
  FILE *f = fopen("/proc/loadavg", "r");
  out[0] = 0;
  if (f) {
    if (fgets(out, (int)n, f)) out[strcspn(out, "\n")] = 0;
    fclose(f);
  }
}

static double us(int64_t ns) { return (double)ns / 1e3; }

static void row(const char *name, const io_late_hist_t *h, const char *extra) {
  printf("  %-44s %7.1f %7.1f %7.1f %8.1f   %s\n", name, us(io_late_hist_quantile(h, 0.5)),
         us(io_late_hist_quantile(h, 0.99)), us(io_late_hist_quantile(h, 0.999)), us(h->max_ns), extra);
}

int main(void) {
  const char *env = getenv("TAO_BENCH_SECONDS"), *benv = getenv("TAO_BENCH_BLOCK_S");
  const double seconds = env ? atof(env) : 60.0, block = benv ? atof(benv) : 10.0;
  const int rounds = (int)(seconds / block + 0.5) > 0 ? (int)(seconds / block + 0.5) : 1;
  io_rt_setup_t rt = io_rt_setup(80, 0);
  char load0[128], load1[128];
  load(load0, sizeof load0);
  printf("bench_io_rt: bare 1 kHz loop, %d x %.0f s blocks alternating with cyclictest -m -p 80 -i 1000; "
         "SCHED_FIFO %s, mlockall %s, CPU latency request 0 us %s\n",
         rounds, block, rt.sched_fifo ? "granted" : "NOT permitted (SCHED_OTHER)", rt.mlocked ? "ok" : "not permitted",
         rt.pm_qos_fd >= 0 ? "held" : "NOT held (no /dev/cpu_dma_latency access)");
  printf("  load average at start: %s\n", load0);
  fflush(stdout);
  loop_stats_t fw = {0}, noqos = {0};
  long ct_cycles = 0;
  int have_ct = 1;
  io_late_hist_reset(&h_fw);
  io_late_hist_reset(&h_ct);
  io_late_hist_reset(&h_noqos);
  for (int r = 0; r < rounds; ++r) {
    run_loop(block, &h_fw, &fw);
    if (have_ct && run_cyclictest(block, &h_ct, &ct_cycles) != 0) {
      have_ct = 0;
      printf("  cyclictest did not run (apt package rt-tests, root for SCHED_FIFO): no anchor\n");
    }
    /* The firmware's clock without the 0 us CPU latency request (cyclictest, which holds one too, is done). */
    if (rt.pm_qos_fd >= 0) {
      io_rt_release(&rt);
      run_loop(block / 2, &h_noqos, &noqos);
      rt = io_rt_setup(80, 0); /* ask again for the next round */
    }
  }
  load(load1, sizeof load1);
  char extra[160];
  printf("  wake-up lateness [us]                          p50     p99   p99.9      max\n");
  snprintf(extra, sizeof extra, "%ld cycles, %lld missed, %lld overruns", fw.cycles, (long long)fw.missed,
           (long long)fw.overruns);
  row("firmware clock (io_rt, as tao_firmware runs)", &h_fw, extra);
  if (have_ct) {
    snprintf(extra, sizeof extra, "%ld cycles (anchor)", ct_cycles);
    row("cyclictest -m -p 80 -i 1000", &h_ct, extra);
  }
  if (noqos.cycles > 0) {
    snprintf(extra, sizeof extra, "%ld cycles, %lld missed (for the cause: the VM's idle vCPU halts)", noqos.cycles,
             (long long)noqos.missed);
    row("firmware clock, no 0 us CPU latency request", &h_noqos, extra);
  }
  printf("  load average at end: %s\n", load1);
  if (have_ct) {
    const double r50 = (double)io_late_hist_quantile(&h_fw, 0.5) / (double)(io_late_hist_quantile(&h_ct, 0.5) > 0 ? io_late_hist_quantile(&h_ct, 0.5) : 1);
    const double r99 = (double)io_late_hist_quantile(&h_fw, 0.99) / (double)(io_late_hist_quantile(&h_ct, 0.99) > 0 ? io_late_hist_quantile(&h_ct, 0.99) : 1);
    /* 1 us bins: a ratio of small numbers is within 1.2x when within one bin of it */
    const int ok50 = io_late_hist_quantile(&h_fw, 0.5) <= 1.2 * (double)io_late_hist_quantile(&h_ct, 0.5) + 1000;
    const int ok99 = io_late_hist_quantile(&h_fw, 0.99) <= 1.2 * (double)io_late_hist_quantile(&h_ct, 0.99) + 1000;
    printf("target: p50 and p99 within 1.2x of cyclictest's (same run; or within one 1 us bin of it): p50 %.2fx, "
           "p99 %.2fx -> %s\n", r50, r99,
           ok50 && ok99 ? "MET" : "NOT met");
  } else {
    printf("target: p50 and p99 within 1.2x of cyclictest's: NOT measured (no cyclictest)\n");
  }
  printf("target: missed deadlines counted, never caught up in a burst: %lld missed; latest start against the "
         "deadline a cycle ran for %.1f us (< 1000: no cycle ran for a deadline a period old) -> %s\n",
         (long long)fw.missed, us(fw.served_late_max_ns), fw.served_late_max_ns < 1000000 ? "MET" : "NOT met");
  printf("(issue 6) 0 missed cycles in %ld: %s\n", fw.cycles, fw.missed == 0 ? "met" : "NOT met (see the load)");
  io_rt_release(&rt);
  return 0;
}
