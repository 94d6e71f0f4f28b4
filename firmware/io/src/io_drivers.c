/* The firmware's drivers (see tao/io_loop.h): lockstep, where the robot's SYNC is the clock, and real time, on
 * the firmware's own absolute deadlines. Both call fw_cycle() once per period. */
#include <math.h>
#include <stdio.h>

#include "io_fw.h"

/* A period whose SYNC came but whose joint state + wrench did not follow within --feedback-timeout-ms: the core
 * runs it on the previous feedback (its FEEDBACK_LOST watchdog counts it), decided by the wall clock, so from
 * here on the run is no function of its inputs. Said once per stretch (IO_LOCKSTEP_FEEDBACK_TEXT) and counted. */
static void note_feedback(fw_t *fw, int a, int64_t cycle, int64_t period_us, int fresh) {
  if (fresh) {
    fw->feedback_missing[a] = 0;
    return;
  }
  fw->feedback_missed_cycles++;
  if (fw->feedback_missing[a]) return;
  fw->feedback_missing[a] = 1;
  char text[IO_TEXT_MAX];
  snprintf(text, sizeof text, "lockstep: no joint state + wrench of cycle %lld within %lld ms of its SYNC: "
           IO_LOCKSTEP_FEEDBACK_TEXT, (long long)cycle, (long long)(fw->opt.feedback_timeout_us / 1000));
  fw_post_event(fw, cycle * period_us, cycle, fw->opt.arms[a], TAO_EVENT_T_KIND_WARN, fw->out[a].mode,
                fw->out[a].mode, 0, text);
}

/* One bus per arm, each robot (emulator) its own clock source: a cycle runs when every bus has given SYNC of
 * that cycle. A bus whose SYNC came while another was still silent keeps it pending (its robot is waiting for
 * the command of that cycle), so arms that start at different moments line up on the same cycle. */
static int run_lockstep(fw_t *fw, volatile int *stop) {
  int64_t period_us = (int64_t)llround(fw->params[0].dt * 1e6);
  int pending[IO_NARMS] = {0, 0}, pend_fresh[IO_NARMS] = {0, 0};
  uint32_t pend_cycle[IO_NARMS] = {0, 0};
  while (!*stop && (fw->opt.max_cycles == 0 || fw->cycles_run < fw->opt.max_cycles)) {
    int n_pending = 0;
    for (int a = 0; a < fw->opt.narms; ++a) {
      if (!pending[a]) {
        /* After one SYNC timeout the wait shrinks to one period: the fallback clock then runs at about 1 kHz. */
        int64_t timeout_us = fw->bus_silent ? period_us : fw->opt.sync_timeout_us;
        uint32_t k = 0;
        int fr = 0;
        if (io_bus_wait_cycle(&fw->bus[a], timeout_us, fw->opt.feedback_timeout_us, &k, &fr)) {
          pending[a] = 1;
          pend_cycle[a] = k;
          pend_fresh[a] = fr;
        }
      }
      n_pending += pending[a];
    }
    if (!fw->have_cycle && n_pending < fw->opt.narms) continue; /* not every robot is up yet */
    /* The cycle to run: the lowest pending one (all equal in a healthy lockstep). */
    int64_t cycle = -1;
    for (int a = 0; a < fw->opt.narms; ++a)
      if (pending[a] && (cycle < 0 || (int64_t)pend_cycle[a] < cycle)) cycle = (int64_t)pend_cycle[a];
    int fresh[IO_NARMS] = {0, 0};
    if (cycle >= 0) {
      if (fw->bus_silent) {
        fw_post_event(fw, cycle * period_us, cycle, -1, TAO_EVENT_T_KIND_WARN, 0, 0, 0, "SYNC is back: lockstep resumes");
        fw->bus_silent = 0;
      }
      for (int a = 0; a < fw->opt.narms; ++a)
        if (pending[a] && (int64_t)pend_cycle[a] == cycle) {
          fresh[a] = pend_fresh[a];
          pending[a] = 0;
          note_feedback(fw, a, cycle, period_us, fresh[a]);
        }
      /* SYNC carries 32 bits (49 days of cycles). A SYNC that goes back is a robot restart: the core's TIME
       * fault handles it (cycle and t_us must increase). */
    } else {
      /* Bus silence: keep the core running on the fallback clock (last cycle + 1) without fresh feedback,
       * so its FEEDBACK_LOST watchdog fires after feedback_timeout_s and the mode machine goes to FAULT. */
      cycle = fw->last_cycle + 1;
      fw->bus_silence_cycles++;
      if (!fw->bus_silent) {
        char text[IO_TEXT_MAX];
        snprintf(text, sizeof text, "bus silence: no SYNC for %lld ms after cycle %lld; running on the fallback "
                 "clock without fresh feedback", (long long)(fw->opt.sync_timeout_us / 1000), (long long)fw->last_cycle);
        fw_post_event(fw, cycle * period_us, cycle, -1, TAO_EVENT_T_KIND_WARN, 0, 0, 0, text);
        fw->bus_silent = 1;
      }
    }
    fw->last_cycle = cycle;
    fw->have_cycle = 1;
    fw_cycle(fw, cycle, cycle * period_us, fresh, 0);
  }
  return 0;
}

static int run_realtime(fw_t *fw, volatile int *stop) {
  int64_t period_ns = (int64_t)llround(fw->params[0].dt * 1e9);
  io_late_hist_reset(&fw->late);
  io_rt_clock_start(&fw->clock, period_ns);
  int64_t t_start_ns = fw->clock.next_ns - period_ns;
  int64_t phase_rx_ns = 0; /* the SYNC arrival the phase lock last used */
  while (!*stop && (fw->opt.max_cycles == 0 || fw->cycles_run < fw->opt.max_cycles)) {
    int64_t late = io_rt_clock_wait(&fw->clock);
    int64_t deadline_ns = fw->clock.next_ns - period_ns; /* the deadline we just woke for */
    io_late_hist_add(&fw->late, late);
    int fresh[IO_NARMS] = {0, 0};
    for (int a = 0; a < fw->opt.narms; ++a) {
      io_bus_poll(&fw->bus[a]);
      fresh[a] = fw->bus[a].js_new && fw->bus[a].wr_new;
      fw->bus[a].js_new = fw->bus[a].wr_new = 0;
    }
    /* Cycle index and core time from the absolute clock: a missed deadline shows as a cycle jump. */
    int64_t cycle = (deadline_ns - t_start_ns) / period_ns;
    fw_cycle(fw, cycle, deadline_ns / 1000, fresh, (int32_t)(late > INT32_MAX ? INT32_MAX : late));
    fw->last_cycle = cycle;
    /* Phase lock to the robot's clock (the first arm's bus; io_rt_phase_shift): later deadlines, and the
     * origin the cycle index counts from, move together, so the index still advances by one per period. */
    const int64_t rx_ns = fw->bus[0].sync_rx_ns;
    if (rx_ns != 0 && rx_ns != phase_rx_ns) {
      const int64_t shift = io_rt_phase_shift(deadline_ns, rx_ns, period_ns, phase_rx_ns == 0);
      phase_rx_ns = rx_ns;
      io_rt_clock_shift(&fw->clock, shift);
      t_start_ns += shift;
    }
    io_rt_clock_done(&fw->clock);
  }
  return 0;
}

int fw_run(fw_t *fw, volatile int *stop) { return fw->opt.lockstep ? run_lockstep(fw, stop) : run_realtime(fw, stop); }

