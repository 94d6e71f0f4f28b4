// The real-time clock: absolute deadlines (N waits take at least N periods, however long the work),
// missed deadlines counted instead of bursting, and the lateness histogram's quantiles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <ctime>

#include "tao/io_rt.h"

TEST(IoRt, HistogramQuantilesFollowTheSamples) {
  static io_late_hist_t h;  // 80 kB: not on the stack
  io_late_hist_reset(&h);
  for (int i = 0; i < 1000; ++i) io_late_hist_add(&h, i * 1000);  // 0..999 us
  EXPECT_EQ(io_late_hist_quantile(&h, 0.5), 500 * 1000);
  EXPECT_EQ(io_late_hist_quantile(&h, 0.99), 990 * 1000);
  EXPECT_EQ(h.max_ns, 999 * 1000);
  io_late_hist_add(&h, 50 * 1000 * 1000);  // 50 ms lands in the overflow bin; max is kept exactly
  EXPECT_EQ(io_late_hist_quantile(&h, 1.0), 50 * 1000 * 1000);
}

TEST(IoRt, DeadlinesAreAbsoluteSoTheLoopNeverRunsFast) {
  constexpr int64_t kPeriod = 1000000;  // 1 ms
  constexpr int kCycles = 50;
  io_rt_clock_t c;
  int64_t t0 = io_now_ns();
  io_rt_clock_start(&c, kPeriod);
  for (int i = 0; i < kCycles; ++i) {
    EXPECT_GE(io_rt_clock_wait(&c), 0);
    io_rt_clock_done(&c);
  }
  // Lower bound only (a loaded CI machine may be late, never early): the kCycles-th deadline is t0 + kCycles periods.
  EXPECT_GE(io_now_ns() - t0, kCycles * kPeriod);
}

TEST(IoRt, AStallIsCountedAsMissedCyclesNotCaughtUpInABurst) {
  constexpr int64_t kPeriod = 1000000;
  io_rt_clock_t c;
  io_rt_clock_start(&c, kPeriod);
  struct timespec stall = {0, 10 * 1000 * 1000};  // 10 ms of "work"
  nanosleep(&stall, nullptr);
  int64_t t = io_now_ns();
  io_rt_clock_wait(&c);
  EXPECT_GE(c.missed_cycles, 8) << "about 9-10 deadlines passed during the stall";
  // After the catch-up the clock must sleep to future deadlines, not return at once for each missed one:
  // the next deadline lies 0..1 period ahead (the stall's phase), the two after it a full period each, and
  // clock_nanosleep(TIMER_ABSTIME) never returns early, so three waits span at least two periods.
  const int64_t t_catchup = io_now_ns();
  for (int i = 0; i < 3; ++i) io_rt_clock_wait(&c);
  EXPECT_GE(io_now_ns() - t_catchup, 2 * kPeriod);
  EXPECT_GE(t_catchup, t);
}

TEST(IoRt, AWakeUpMoreThanAPeriodLateRunsOneCycleForTheNewestDeadlineAndCountsTheRest) {
  constexpr int64_t T = 1000000;
  io_rt_clock_t c;
  io_rt_clock_start(&c, T);
  c.next_ns = 10 * T;  // made-up times: the deadline slept for is 10 T
  // On time (30 us late): deadline 10 T served, next 11 T, nothing missed.
  EXPECT_EQ(io_rt_clock_woke(&c, 10 * T + 30000), 30000);
  EXPECT_EQ(c.next_ns, 11 * T);
  EXPECT_EQ(c.missed_cycles, 0);
  // Woken 1.5 T late for 11 T: 12 T has passed as well. The cycle runs for 12 T (next - T) and 11 T is a
  // missed cycle; the next sleep is for 13 T, in the future: no second cycle right behind this one.
  EXPECT_EQ(io_rt_clock_woke(&c, 11 * T + 3 * T / 2), 3 * T / 2);  // the lateness against the deadline slept for
  EXPECT_EQ(c.next_ns - T, 12 * T);
  EXPECT_EQ(c.missed_cycles, 1);
  EXPECT_GT(c.next_ns, 11 * T + 3 * T / 2);
  // 4.2 T late for 13 T: 14 .. 17 T passed too; 13 .. 16 T are missed, 17 T runs, 18 T is next.
  EXPECT_EQ(io_rt_clock_woke(&c, 13 * T + 4200000), 4200000);
  EXPECT_EQ(c.missed_cycles, 5);
  EXPECT_EQ(c.next_ns, 18 * T);
  // Just under a period late: still this deadline's cycle (late, but not missed).
  EXPECT_EQ(io_rt_clock_woke(&c, 18 * T + T - 1), T - 1);
  EXPECT_EQ(c.missed_cycles, 5);
  EXPECT_EQ(c.next_ns, 19 * T);
}

TEST(IoRt, TheCpuLatencyRequestIsHeldOrItsRefusalSaidAndReleaseDropsIt) {
  io_rt_setup_t s = io_rt_setup(0, 0);  // priority 0: no SCHED_FIFO, no mlockall; the PM QoS request only
  EXPECT_EQ(s.sched_fifo, 0);
  EXPECT_EQ(s.mlocked, 0);
  if (s.pm_qos_fd >= 0) {
    EXPECT_EQ(s.pm_qos_errno, 0);
  } else {
    EXPECT_NE(s.pm_qos_errno, 0) << "not held, and no reason given";
  }
  io_rt_release(&s);
  EXPECT_EQ(s.pm_qos_fd, -1);
  io_rt_release(&s);  // twice is harmless (fw_shutdown after a failed start)
  io_rt_setup_t none = io_rt_setup(0, -1);
  EXPECT_EQ(none.pm_qos_fd, -1);
  EXPECT_EQ(none.pm_qos_errno, 0);
}

TEST(IoRt, ThePhaseLockPutsTheDeadlineHalfAPeriodAfterTheRobotsSyncAndHoldsItThroughJitter) {
  const int64_t T = 1000000;  // 1 ms [ns]
  // First SYNC: the whole error at once, wrapped to [-T/2, T/2): a deadline 100 us after the SYNC moves
  // 400 us later; one 100 us before it (900 us after the previous one) moves 400 us earlier.
  EXPECT_EQ(io_rt_phase_shift(5 * T + 100000, 5 * T, T, 1), 400000);
  EXPECT_EQ(io_rt_phase_shift(5 * T - 100000, 5 * T, T, 1), -400000);
  EXPECT_EQ(io_rt_phase_shift(7 * T + T / 2, 3 * T, T, 1), 0);  // already locked, whatever the periods between
  // Then 1/8 of the error per cycle, at most T/20: a 400 us error takes 50 us steps, not one jump.
  EXPECT_EQ(io_rt_phase_shift(T / 2 + 400000, 0, T, 0), -50000);
  EXPECT_EQ(io_rt_phase_shift(T / 2 + 8000, 0, T, 0), -1000);
  // Closed loop: a robot whose SYNC arrives with +-30 us of jitter (deterministic pseudo-random), a
  // firmware starting at the worst phase (its deadline on the SYNC): locked within 5 us of T/2 on average,
  // never drifting back towards the edge.
  int64_t deadline = 0, offset_sum = 0;
  uint32_t r = 12345;
  bool first = true;
  double worst = 0;
  for (int k = 0; k < 2000; ++k) {
    r = r * 1664525u + 1013904223u;
    const int64_t jitter = static_cast<int64_t>(r >> 16) % 60001 - 30000;
    const int64_t sync_rx = k * T + jitter;
    const int64_t shift = io_rt_phase_shift(deadline, sync_rx, T, first);
    first = false;
    deadline += T + shift;
    if (k >= 100) {
      const int64_t phase = deadline - ((k + 1) * T);  // next deadline relative to the next nominal SYNC
      offset_sum += phase;
      worst = std::max(worst, std::fabs(static_cast<double>(phase - T / 2)));
    }
  }
  EXPECT_NEAR(static_cast<double>(offset_sum) / 1900.0, T / 2, 5000.0);
  EXPECT_LT(worst, 0.1 * T);  // jitter through the 1/8 filter: far from the edges at 0 and T
}
