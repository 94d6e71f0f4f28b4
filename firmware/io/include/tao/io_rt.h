/* tao/io_rt.h — the real-time loop's clock: absolute deadlines, scheduling, lateness statistics.
 *
 * Absolute deadlines (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)) so that the period never drifts with
 * the step's duration; SCHED_FIFO and mlockall where the kernel permits (an unprivileged user or a container
 * usually gets EPERM: io_rt_setup() says so and the loop runs anyway under SCHED_OTHER).
 *
 * io_rt_setup(80, 0) asks for what `cyclictest -m -p 80` asks for, because the wake-up lateness is measured
 * against it (firmware/io/bench/bench_io_rt.c): SCHED_FIFO + mlockall, a CPU wake-up latency request of 0 us
 * (PM QoS, /dev/cpu_dma_latency, held open for the run) — on this VM the idle vCPU then polls instead of
 * halting (cpuidle haltpoll; bench_io_rt measures the loop without it too) — and a timer slack of 1 ns (the
 * kernel's default 50 us slack applies to SCHED_OTHER sleeps, i.e. whenever SCHED_FIFO was refused). */
#ifndef TAO_IO_RT_H
#define TAO_IO_RT_H

#include <stdint.h>
#include <time.h>

#ifdef __cplusplus
extern "C" {
#endif

int64_t io_now_ns(void); /* CLOCK_MONOTONIC [ns] */

typedef struct {
  int sched_fifo;   /* 1 if SCHED_FIFO was granted */
  int mlocked;      /* 1 if mlockall(MCL_CURRENT|MCL_FUTURE) succeeded */
  int fifo_errno;   /* why not, else 0 */
  int mlock_errno;
  int pm_qos_fd;    /* /dev/cpu_dma_latency holding a 0 us request (closed by io_rt_release), else -1 */
  int pm_qos_errno; /* why not, else 0 */
} io_rt_setup_t;

/* For the calling thread, with `priority` 1..99: SCHED_FIFO at `priority`, mlockall, timer slack 1 ns (0 = none
 * of these). With cpu_latency_us >= 0 a PM QoS request that idle CPUs wake within that many us (held until
 * io_rt_release; < 0 = not asked). Never fails: what was refused is in the result. */
io_rt_setup_t io_rt_setup(int priority, int32_t cpu_latency_us);
/* Drop the PM QoS request (the kernel drops it too when the process exits). */
void io_rt_release(io_rt_setup_t *s);
/* SCHED_FIFO at `priority` for the calling thread only (0: SCHED_OTHER); 0 or the errno. Threads created
 * afterwards inherit it (glibc's default PTHREAD_INHERIT_SCHED). */
int io_rt_thread_fifo(int priority);

/* Lateness histogram: 1 us bins up to 10 ms, the rest in the last bin; fixed storage, no allocation. */
#define IO_LATE_BINS 10001
typedef struct {
  uint64_t bins[IO_LATE_BINS];
  uint64_t count;
  int64_t max_ns;
} io_late_hist_t;

void io_late_hist_reset(io_late_hist_t *h);
void io_late_hist_add(io_late_hist_t *h, int64_t late_ns);
/* Quantile q in [0,1] [ns], bin resolution (1 us); 0 when empty. */
int64_t io_late_hist_quantile(const io_late_hist_t *h, double q);

/* The absolute-deadline clock of the real-time loop. */
typedef struct {
  int64_t period_ns;
  int64_t next_ns;        /* next deadline, CLOCK_MONOTONIC [ns] */
  int64_t missed_cycles;  /* deadlines skipped because we woke more than a period late */
  int64_t overruns;       /* steps that ended after the next deadline */
} io_rt_clock_t;

void io_rt_clock_start(io_rt_clock_t *c, int64_t period_ns);
/* Sleep until the next deadline; returns the wake-up lateness [ns] (>= 0) against the deadline slept for.
 * A wake-up (or a cycle's work) more than a period late means later deadlines are gone too: they are counted
 * in missed_cycles and the cycle runs for the newest deadline passed (next_ns - period_ns afterwards), so one
 * wake-up runs one cycle, never a burst of catch-up cycles. */
int64_t io_rt_clock_wait(io_rt_clock_t *c);
/* The bookkeeping of io_rt_clock_wait after the sleep, at time now_ns (pure; unit-tested with made-up times):
 * returns the lateness against next_ns, skips and counts the deadlines that passed after it. */
int64_t io_rt_clock_woke(io_rt_clock_t *c, int64_t now_ns);
/* Call when the cycle's work is done: counts an overrun when it ended past the next deadline. */
void io_rt_clock_done(io_rt_clock_t *c);
/* Move every later deadline by shift_ns (the phase lock below). */
void io_rt_clock_shift(io_rt_clock_t *c, int64_t shift_ns);

/* Phase lock to the robot's clock. The robot sends SYNC + state at the start of its period and takes the
 * command until the period's end; two free-running 1 kHz clocks at an unlucky phase put the firmware's wake-up
 * next to the SYNC, where jitter decides whether the command answers this period or the last (stale). Locked,
 * the firmware wakes half a period after the SYNC arrives: the state is in, and the command has half a period
 * to reach the robot. Given a deadline and the arrival time of the newest SYNC before it, the shift [ns] to
 * apply to the next deadlines: the whole phase error the first time (`first`), then 1/8 of it, at most
 * period/20 per cycle (jitter is filtered, drift between two clocks followed). Error wrapped to [-T/2, T/2). */
int64_t io_rt_phase_shift(int64_t deadline_ns, int64_t sync_rx_ns, int64_t period_ns, int first);

#ifdef __cplusplus
}
#endif
#endif /* TAO_IO_RT_H */
