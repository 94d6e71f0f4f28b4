/* LCM C <-> C round trip: the anchor of the chunk latency figures (issue 21; bench_hil.py prints it next to
 * them). Two processes on the LCM URL (inside scripts/netns.sh): the parent publishes a ping the size of a
 * policy chunk (tao_chunk_t, K = 16 frames), the child's handler publishes it straight back, the parent's
 * handler stamps the return. Both handle with lcm_handle_timeout, as the firmware's io thread does; both
 * under SCHED_OTHER, as lcm-gen C code runs unless told otherwise. One ping every 2 ms, TAO_BENCH_LCM_N
 * (3000) of them. Prints p50/p99/p99.9/max [us] and, for bench_hil.py, a line "lcm_rtt_us p50 p99 p99.9 max". */
#define _GNU_SOURCE
#include <lcm/lcm.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "tao/io_rt.h"
#include "tao_chunk_t.h"

enum { kNj = 7 }; /* the G1 arm's joints */
static const char *kUrl = "udpm://239.255.76.67:7667?ttl=0";
static io_late_hist_t rtt;
static int64_t got_seq = -1;

static void on_ping(const lcm_recv_buf_t *rb, const char *ch, void *user) {
  (void)ch;
  lcm_publish((lcm_t *)user, "TAO_BENCH_PONG", rb->data, rb->data_size);
}

static void on_pong(const lcm_recv_buf_t *rb, const char *ch, void *user) {
  (void)ch;
  (void)user;
  const int64_t now = io_now_ns();
  int64_t sent, seq;
  if (rb->data_size < 16) return;
  memcpy(&seq, rb->data, 8);
  memcpy(&sent, (const char *)rb->data + 8, 8);
  io_late_hist_add(&rtt, now - sent);
  got_seq = seq;
}

static int echo(void) {
  lcm_t *l = lcm_create(kUrl);
  if (!l) return 2;
  lcm_subscribe(l, "TAO_BENCH_PING", on_ping, l);
  for (;;) lcm_handle_timeout(l, 100);
}

int main(void) {
  const char *env = getenv("TAO_BENCH_LCM_N");
  const long n = env ? atol(env) : 3000;
  /* the payload: an encoded chunk of K = 16 frames (what the policy sends), its first 16 bytes overwritten */
  double q[16 * kNj], w[16 * 6], g[16];
  memset(q, 0, sizeof q);
  memset(w, 0, sizeof w);
  memset(g, 0, sizeof g);
  double *qp[16], *wp[16];
  for (int k = 0; k < 16; ++k) {
    qp[k] = q + k * kNj;
    wp[k] = w + k * 6;
  }
  tao_chunk_t c = {.num_frames = 16, .num_joints = kNj, .q_target = qp, .wrench_d = wp, .gripper = g,
                   .model_id = (char *)"bench"};
  const int size = tao_chunk_t_encoded_size(&c);
  unsigned char *buf = (unsigned char *)malloc((size_t)size);
  if (!buf || tao_chunk_t_encode(buf, 0, size, &c) < 0) return 1;

  pid_t child = fork();
  if (child == 0) return echo();
  lcm_t *l = lcm_create(kUrl);
  if (!l) {
    fprintf(stderr, "bench_lcm_rtt: lcm_create failed (run inside scripts/netns.sh)\n");
    kill(child, SIGKILL);
    return 2;
  }
  lcm_subscribe(l, "TAO_BENCH_PONG", on_pong, NULL);
  io_late_hist_reset(&rtt);
  long lost = 0;
  const struct timespec gap = {0, 2000000};
  for (long i = -200; i < n; ++i) { /* the first 200: the child starting up, not counted */
    if (i == 0) io_late_hist_reset(&rtt);
    const int64_t seq = i, t = io_now_ns();
    memcpy(buf, &seq, 8);
    memcpy(buf + 8, &t, 8);
    lcm_publish(l, "TAO_BENCH_PING", buf, (unsigned)size);
    while (got_seq != seq && io_now_ns() - t < 100000000LL) lcm_handle_timeout(l, 100);
    if (got_seq != seq && i >= 0) ++lost;
    nanosleep(&gap, NULL);
  }
  kill(child, SIGTERM);
  waitpid(child, NULL, 0);
  lcm_destroy(l);
  free(buf);
  char load[128] = "";
  FILE *f = fopen("/proc/loadavg", "r");
  if (f) {
    if (fgets(load, sizeof load, f)) load[strcspn(load, "\n")] = 0;
    fclose(f);
  }
  const double p50 = (double)io_late_hist_quantile(&rtt, 0.5) / 1e3, p99 = (double)io_late_hist_quantile(&rtt, 0.99) / 1e3,
               p999 = (double)io_late_hist_quantile(&rtt, 0.999) / 1e3, mx = (double)rtt.max_ns / 1e3;
  printf("bench_lcm_rtt: LCM C<->C round trip, %d-byte message, %ld pings (%ld lost); load average %s\n", size,
         (long)rtt.count, lost, load);
  printf("  round trip [us]: p50 %.0f  p99 %.0f  p99.9 %.0f  max %.0f\n", p50, p99, p999, mx);
  printf("lcm_rtt_us %.0f %.0f %.0f %.0f\n", p50, p99, p999, mx);
  return 0;
}
