/* tao/io_loop.h — the firmware: per-arm core + bus, the 1 kHz cycle, lockstep and real-time drivers, replay.
 * Sources: io_fw.c (options, start-up, shutdown), io_cycle.c (the cycle), io_drivers.c (lockstep, real time),
 * io_publish.c (record, telemetry, state, events, stats); io_fw.h declares what they share.
 *
 * One cycle (fw_cycle), for every arm in core order:
 *   feedback of the bus -> rec_input (the input as recorded) -> tao_core_input_t (fw_input_from_rec: the SAME
 *   function rebuilds it in replay) -> chunk due this cycle -> tao_core_step -> JOINT_CMD on the bus
 *   -> record (input, chunk, output), telemetry (decimated), 30 Hz state, events, 1 Hz io stats.
 * Nothing on this path allocates, locks or makes a blocking syscall; the lockstep wait for SYNC is the clock
 * itself, and the wait for a synchronous chunk (lockstep --sync-policy) is simulated inference time. */
#ifndef TAO_IO_LOOP_H
#define TAO_IO_LOOP_H

#include <stdint.h>

#include "tao/core.h"
#include "tao/io_bus.h"
#include "tao/io_lcm.h"
#include "tao/io_rt.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  int lockstep;                     /* 1 lockstep (robot is the clock), 0 real time */
  int narms;
  int arms[IO_NARMS];               /* tao_arm_t per core index */
  const char *can[IO_NARMS];        /* bus spec per arm */
  const char *lcm_url;
  const char *log_path;             /* NULL = no record */
  const char *config_path;
  const char *config_text;          /* file contents (recorded in the log's meta) */
  int64_t max_cycles;               /* stop after this many cycles, 0 = until signalled */
  int telemetry_decimation;         /* telemetry every N cycles (1 = 1 kHz), 0 = off */
  int telemetry_batch;              /* telemetry samples per LCM message (10) */
  int state_every;                  /* cycles between 30 Hz states (33) */
  int chunk_every_states;           /* lockstep sync inference: a chunk is requested every N-th state (6 -> 5 Hz) */
  int sync_policy;                  /* lockstep: wait for the requested chunk (deterministic episodes) */
  int policy_latency_cycles;        /* lockstep sync: the chunk enters the core this many cycles after its observation */
  int64_t chunk_wait_us;            /* lockstep sync: give up waiting for a chunk after this long (wall) */
  int64_t sync_timeout_us;          /* lockstep: no SYNC for this long = bus silence (wall) */
  int64_t feedback_timeout_us;      /* lockstep: joint state + wrench of cycle k must follow SYNC(k) within this */
  int rt_priority;                  /* real time: SCHED_FIFO priority of the loop (0 = don't ask) */
  int io_priority;                  /* real time: SCHED_FIFO priority of the LCM threads (0 = SCHED_OTHER) */
  int32_t cpu_latency_us;           /* PM QoS request while running, both modes (0; < 0 = not asked) */
  int rezero_at_start;              /* deliver TAO_CMD_REZERO on the first cycle with fresh feedback */
  int quiet;
} fw_options_t;

void fw_options_default(fw_options_t *o);

/* The bus as a safety contract (io_reports.c): the robot's watchdogs count firmware cycles, not wall time. */
#define IO_HB_PERIOD_CYCLES 100    /* HEARTBEAT_FW every 100 cycles (g1_arm.dbc: 100 ms) */
#define IO_HB_TIMEOUT_CYCLES 300   /* HEARTBEAT_ROBOT (every 100 ms) overdue: 3 missed -> link lost */
#define IO_SYNC_TIMEOUT_CYCLES 10  /* real time: no SYNC for 10 cycles -> link lost (half the robot's 20-period
                                    * command timeout: the firmware knows before the robot gives up on it) */
#define IO_ESTOP_REPEAT_CYCLES 10  /* ESTOP_FW repeated every 10 ms while active (g1_arm.dbc) */

typedef struct {
  int started;                      /* 1 once the robot's SYNC was heard: the watchdogs run from then */
  int64_t hb_cycle, sync_cycle;     /* cycle at which the newest HEARTBEAT_ROBOT / SYNC was seen */
  uint64_t hb_seen, sync_seen;      /* the bus's counts then */
  uint64_t lost_cycles;             /* cycles with the link lost */
  uint64_t gap_cycles;              /* real time: cycles without a new SYNC (their command held) */
  uint32_t fault_sent;              /* FAULT_ACTIVE of the last FAULT_FW */
  int estop_sent;                   /* ESTOP_ACTIVE of the last ESTOP_FW */
  int64_t estop_cycle;              /* cycle of the last ESTOP_FW */
} fw_link_watch_t;

/* A chunk waiting for its delivery cycle (lockstep sync inference), or delivered on arrival (real time). */
typedef struct {
  int pending;
  int64_t deliver_cycle;
  io_chunk_t c;
} fw_pending_chunk_t;

typedef struct {
  fw_options_t opt;
  tao_core_params_t params[IO_NARMS];
  tao_core_t core[IO_NARMS];
  tao_core_output_t out[IO_NARMS];
  io_bus_t bus[IO_NARMS];
  int bus_open[IO_NARMS];
  io_lcm_t *lcm;
  io_rt_setup_t rt;
  io_late_hist_t late;              /* real time: wake-up lateness since start */
  io_rt_clock_t clock;
  fw_pending_chunk_t pend[IO_NARMS];
  tao_core_gains_t gains_in[IO_NARMS]; /* the core's gain change, filled from the io_gains_t on delivery */
  int32_t last_mode[IO_NARMS];
  uint32_t last_latched[IO_NARMS];
  fw_link_watch_t link[IO_NARMS];   /* the robot's watchdogs and the firmware's reports (io_reports.c) */
  int rezero_done[IO_NARMS];
  int have_feedback[IO_NARMS];      /* 1 once fresh feedback arrived (states are published from then on) */
  io_out_t last_request[IO_NARMS];  /* the state that asked for the chunk in wait (re-sent on retry) */
  io_out_t msg;                     /* the message the loop thread is building (io_publish.c) */
  int64_t chunk_retries;            /* lockstep sync: requests re-sent because the chunk was late */
  int policy_alive;                 /* lockstep sync: 0 after a chunk wait timed out, until a chunk arrives */
  int64_t cycles_run;
  int64_t state_count;
  int64_t bus_silence_cycles;       /* lockstep: cycles run on the fallback clock for lack of SYNC */
  int bus_silent;                   /* lockstep: 1 while no SYNC arrives (fallback clock) */
  int64_t feedback_missed_cycles;   /* lockstep: cycles whose SYNC came but not their feedback in time */
  int feedback_missing[IO_NARMS];   /* lockstep: 1 from such a cycle until fresh feedback is back (one event) */
  int64_t last_cycle;
  int have_cycle;
} fw_t;

/* The words of the WARN events of the lockstep watchdogs: a cycle run without its feedback (io_drivers.c), and no
 * chunk within --chunk-wait-ms (io_cycle.c). The recorders refuse a run that has either and the evaluation counts
 * it (taohil.hil_log.LOCKSTEP_WATCHDOG_TEXTS holds the same words). */
#define IO_LOCKSTEP_FEEDBACK_TEXT "the cycle ran on the previous feedback"
#define IO_LOCKSTEP_CHUNK_TEXT "no chunk from the policy within --chunk-wait-ms"

/* Load config (per arm), init cores, open buses and LCM, write the record meta. 0 or -1 with msg. */
int fw_init(fw_t *fw, const fw_options_t *o, char *msg, size_t msg_len);
/* Run until max_cycles, *stop (set by a signal handler), or a fatal I/O error. Returns 0 on a clean stop. */
int fw_run(fw_t *fw, volatile int *stop);
/* Safe hold on every bus (HOLD at the last command), final events, flush the log, close everything. */
void fw_shutdown(fw_t *fw, const char *why);

/* The single place where the recorded input becomes the core's input (live and replay); chunk, gains: NULL if none. */
void fw_input_from_rec(const io_rec_input_t *r, int64_t t_us, const tao_core_chunk_t *chunk,
                       const tao_core_gains_t *gains, tao_core_input_t *in);
/* io_gains_t (LCM side) -> the core's gain change. */
void fw_gains_to_core(const io_gains_t *g, tao_core_gains_t *out);
/* The core's output -> CMD_MODE on the bus: what the numbers in the frame do (io_reports.c). */
uint8_t fw_can_mode(const tao_core_output_t *out);
/* rec_input_t.joint_status (STATUS_Jn in bits 0..13, IO_ROBOT_* above) -> the core's tao_robot_t bits. */
uint32_t fw_robot_from_rec(int32_t joint_status);

#ifdef __cplusplus
}
#endif
#endif /* TAO_IO_LOOP_H */
