/* tao/io_rt.h — the real-time loop's clock: absolute deadlines, scheduling, lateness statistics.
 *
 * Absolute deadlines (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)) so that the period never drifts with
 * the step's duration; SCHED_FIFO and mlockall where the kernel permits (an unprivileged user or a container
 * usually gets EPERM: io_rt_setup() says so and the loop runs anyway under SCHED_OTHER). */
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
} io_rt_setup_t;

/* Try SCHED_FIFO at `priority` (1..99, 0 = don't try) and mlockall; never fails. */
io_rt_setup_t io_rt_setup(int priority);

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
/* Sleep until the next deadline; returns the wake-up lateness [ns] (>= 0). If the deadline is already more
 * than one period gone, the missed deadlines are counted and the schedule moves to the next one in the future
 * (no burst of catch-up cycles). */
int64_t io_rt_clock_wait(io_rt_clock_t *c);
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
