/* Real-time clock and scheduling (see tao/io_rt.h). */
#define _GNU_SOURCE
#include "tao/io_rt.h"

#include <errno.h>
#include <fcntl.h>
#include <sched.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

int64_t io_now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

int io_rt_thread_fifo(int priority) {
  struct sched_param sp;
  memset(&sp, 0, sizeof sp);
  sp.sched_priority = priority;
  /* sched_setscheduler(0, ...) acts on the calling thread (Linux: a thread is a task) */
  return sched_setscheduler(0, priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) == 0 ? 0 : errno;
}

/* A PM QoS request: the CPUs' idle states may wake no slower than `us`; held while the fd is open. */
static int pm_qos_request(int32_t us, int *err) {
  int fd = open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    *err = errno;
    return -1;
  }
  if (write(fd, &us, sizeof us) != (ssize_t)sizeof us) {
    *err = errno;
    close(fd);
    return -1;
  }
  return fd;
}

io_rt_setup_t io_rt_setup(int priority, int32_t cpu_latency_us) {
  io_rt_setup_t s;
  memset(&s, 0, sizeof s);
  s.pm_qos_fd = -1;
  if (priority > 0) {
    s.fifo_errno = io_rt_thread_fifo(priority);
    s.sched_fifo = s.fifo_errno == 0;
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) s.mlocked = 1;
    else s.mlock_errno = errno;
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL); /* no 50 us default slack when SCHED_FIFO is refused */
  }
  if (cpu_latency_us >= 0) s.pm_qos_fd = pm_qos_request(cpu_latency_us, &s.pm_qos_errno);
  return s;
}

void io_rt_release(io_rt_setup_t *s) {
  if (s->pm_qos_fd >= 0) close(s->pm_qos_fd);
  s->pm_qos_fd = -1;
}

void io_late_hist_reset(io_late_hist_t *h) { memset(h, 0, sizeof *h); }

void io_late_hist_add(io_late_hist_t *h, int64_t late_ns) {
  if (late_ns < 0) late_ns = 0;
  int64_t bin = late_ns / 1000;
  if (bin >= IO_LATE_BINS) bin = IO_LATE_BINS - 1;
  h->bins[bin]++;
  h->count++;
  if (late_ns > h->max_ns) h->max_ns = late_ns;
}

int64_t io_late_hist_quantile(const io_late_hist_t *h, double q) {
  if (h->count == 0) return 0;
  uint64_t want = (uint64_t)(q * (double)h->count);
  if (want >= h->count) want = h->count - 1;
  uint64_t seen = 0;
  for (int64_t b = 0; b < IO_LATE_BINS; ++b) {
    seen += h->bins[b];
    if (seen > want) return b == IO_LATE_BINS - 1 ? h->max_ns : b * 1000;
  }
  return h->max_ns;
}

static struct timespec to_ts(int64_t ns) {
  struct timespec ts;
  ts.tv_sec = (time_t)(ns / 1000000000LL);
  ts.tv_nsec = (long)(ns % 1000000000LL);
  return ts;
}

void io_rt_clock_start(io_rt_clock_t *c, int64_t period_ns) {
  memset(c, 0, sizeof *c);
  c->period_ns = period_ns;
  c->next_ns = io_now_ns() + period_ns;
}

int64_t io_rt_clock_woke(io_rt_clock_t *c, int64_t now_ns) {
  const int64_t late = now_ns - c->next_ns;
  if (late >= c->period_ns) { /* the deadlines after the one slept for are gone too: run the newest only */
    const int64_t skipped = late / c->period_ns;
    c->missed_cycles += skipped;
    c->next_ns += skipped * c->period_ns;
  }
  c->next_ns += c->period_ns;
  return late < 0 ? 0 : late;
}

int64_t io_rt_clock_wait(io_rt_clock_t *c) {
  struct timespec ts = to_ts(c->next_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
  }
  return io_rt_clock_woke(c, io_now_ns()); /* stamped first thing after the wake-up, as cyclictest does */
}

void io_rt_clock_done(io_rt_clock_t *c) {
  if (io_now_ns() > c->next_ns) c->overruns++;
}

void io_rt_clock_shift(io_rt_clock_t *c, int64_t shift_ns) { c->next_ns += shift_ns; }

int64_t io_rt_phase_shift(int64_t deadline_ns, int64_t sync_rx_ns, int64_t period_ns, int first) {
  const int64_t half = period_ns / 2;
  int64_t e = (deadline_ns - sync_rx_ns - half) % period_ns; /* phase error: we want deadline = rx + T/2 */
  if (e < -half) e += period_ns;
  if (e >= half) e -= period_ns;
  if (first) return -e;
  const int64_t step = period_ns / 20;
  int64_t s = -e / 8;
  if (s > step) s = step;
  if (s < -step) s = -step;
  return s;
}
