/* tao/io_lcm.h — the firmware's LCM thread and its lock-free handoff to the 1 kHz loop.
 *
 * One thread ("io thread") owns the lcm_t and the record log. It
 *   - receives TAO_CHUNK_<ARM>, pre-checks the raw bytes (sizes, before lcm's decoder allocates by them),
 *     decodes, validates (tao/io_chunk.h), counts every reject by reason, and pushes accepted chunks into a
 *     per-arm SPSC ring that the loop pops;
 *   - receives TAO_GAINS_<ARM> (online gain changes), pre-checks and decodes them and pushes them into a second
 *     per-arm ring; their values are the core's to judge (tao_core_gains_check), so only the form is checked here;
 *   - drains the loop's outbound SPSC ring: publishes state / telemetry / events / stats on LCM and writes the
 *     record entries (and everything published, except io stats) into the LCM event log.
 * The loop side (io_lcm_chunk_*, io_lcm_gains_*, io_lcm_operator_take, io_lcm_post) is wait-free: no locks, no
 * allocation, no syscalls.
 *
 *   - receives TAO_OPERATOR_<ARM> (tao/io_operator.h: checked, counted) and hands the command bits to the loop;
 * Channels: TAO_CHUNK_RIGHT/LEFT, TAO_GAINS_RIGHT/LEFT, TAO_OPERATOR_RIGHT/LEFT (in); TAO_STATE_<ARM>,
 * TAO_TELEMETRY_<ARM>, TAO_EVENT, TAO_IO_STATS (out); TAO_REC_META, TAO_REC_INPUT, TAO_REC_CHUNK, TAO_REC_GAINS,
 * TAO_REC_OUTPUT (log only). */
#ifndef TAO_IO_LCM_H
#define TAO_IO_LCM_H

#include <stddef.h>
#include <stdint.h>

#include "tao/io_chunk.h"

#ifdef __cplusplus
extern "C" {
#endif

#define IO_REC_RAW_MAX 1024 /* [bytes] largest core output struct the record can carry */
#define IO_TEXT_MAX 160

extern const char *const io_arm_name[IO_NARMS]; /* "RIGHT", "LEFT" (channel suffixes) */

typedef enum {
  IO_OUT_STATE = 1,
  IO_OUT_TELEMETRY,
  IO_OUT_EVENT,
  IO_OUT_STATS,
  IO_OUT_REC_INPUT,
  IO_OUT_REC_CHUNK,
  IO_OUT_REC_OUTPUT,
  IO_OUT_FLUSH, /* flush the log to disk (sent at shutdown) */
  IO_OUT_REC_GAINS,
} io_out_kind_t;

/* An online gain change as received (tao.gains_t), fixed size. */
typedef struct {
  int64_t utime, seq;
  int32_t arm, pad_;
  double M[6], D[6], K[6];
  double eta, blend_time, ramp_s;
  char source[48];  /* truncated, NUL-terminated */
} io_gains_t;

typedef struct {
  int64_t cycle;
  io_gains_t gains;
} io_rec_gains_t;

/* Plain-value mirrors of the LCM types (fixed arrays instead of lcm-gen's pointers). */

/* What every per-cycle message of one arm begins with (state, telemetry, record output). */
typedef struct {
  int64_t cycle;
  int8_t arm, gate, mode; /* tao_arm_t, the gate g, tao_mode_t */
  int32_t faults;         /* tao_fault_t bits raised this cycle (the state adds the latched ones) */
} io_arm_head_t;

typedef struct {
  io_arm_head_t head;
  int8_t chunk_request;
  int64_t chunk_seq;
  double q[TAO_KIN_NJ], qd[TAO_KIN_NJ], q_cmd[TAO_KIN_NJ];
  double wrench_ext[6], p_tool[3], R_tool[9];
  double gripper_opening, gripper_force, gripper_cmd; /* measured [m], [N]; commanded [m] */
} io_state_t;

enum { IO_TELEMETRY_BATCH_MAX = 64 };

typedef struct {
  io_arm_head_t head;
  int32_t step_ns, wake_late_ns;
  double q[TAO_KIN_NJ], qd[TAO_KIN_NJ], q_pos[TAO_KIN_NJ], q_cmd[TAO_KIN_NJ];
  double wrench_ext[6], wrench_d[6], wrench_raw[6];
  double blend_s;
} io_telemetry_t;

typedef struct {
  int64_t cycle;
  int8_t arm, kind, mode_from, mode_to;
  int32_t faults;
  char text[IO_TEXT_MAX];
} io_event_t;

typedef struct {
  int64_t cycle;
  int8_t rt_mode, sched_fifo, mlocked;
  int64_t overruns, missed_cycles;
  int32_t late_p50_ns, late_p99_ns, late_max_ns;
  int64_t can_rx_ok, can_rx_bad, can_tx_fail;
  int64_t chunk_retries, feedback_missed;
  char can_transport[64];
} io_stats_t; /* chunk counters are added by the io thread itself */

typedef struct {
  int64_t cycle;
  int8_t arm, feedback_fresh;
  int32_t joint_status, wrench_status, commands;
  double q[TAO_KIN_NJ], qd[TAO_KIN_NJ], tau[TAO_KIN_NJ], wrench_raw[6];
  double gripper_opening, gripper_force; /* the newest GRIPPER_STATE [m], [N] */
  int32_t gripper_status;                /* its GRIP_STATUS bits (0: none yet) */
  int8_t gripper_fresh;                  /* 1: a new valid one arrived for this cycle */
} io_rec_input_t;

typedef struct {
  int64_t cycle;
  io_chunk_t chunk;
} io_rec_chunk_t;

typedef struct {
  io_arm_head_t head;
  double q_cmd[TAO_KIN_NJ];
  int32_t raw_size;
  unsigned char raw[IO_REC_RAW_MAX];
} io_rec_output_t;

typedef struct {
  int32_t kind;    /* io_out_kind_t */
  int32_t pad_;
  int64_t utime;   /* firmware time of the cycle [us]: the LCM utime and the log event timestamp */
  union {
    io_state_t state;
    io_telemetry_t telemetry;
    io_event_t event;
    io_stats_t stats;
    io_rec_input_t rec_input;
    int64_t rec_chunk_cycle; /* IO_OUT_REC_CHUNK: the chunk itself travels in the chunk-record ring */
    io_rec_output_t rec_output;
    io_rec_gains_t rec_gains;
  } u;
} io_out_t;

/* Receive-path counters (monotonic, read with io_lcm_rx_counts). */
typedef struct {
  int64_t ok;
  int64_t rejected[IO_CHUNK_NREASONS]; /* by io_chunk_reason_t; [IO_CHUNK_OK] unused */
} io_rx_counts_t;

typedef struct {
  const char *url;          /* LCM URL, e.g. "udpm://239.255.76.67:7667?ttl=0" */
  int narms;                /* 1 or 2 */
  int arms[IO_NARMS];       /* TAO_ARM_RIGHT=0 / LEFT=1, in core order */
  const char *log_path;     /* LCM event log to write, NULL = none */
  /* Record meta (first event of the log). */
  const char *firmware_version, *config_path, *config_text;
  int32_t period_us, input_size, output_size;
  int8_t rt_mode;
  int out_capacity;         /* outbound ring slots (power of two), 0 = default 16384 */
  int wait_when_full;       /* 1: io_lcm_post waits for room instead of dropping (lockstep) */
  int telemetry_batch;      /* telemetry samples per TAO_TELEMETRY_<ARM> message, 1..IO_TELEMETRY_BATCH_MAX
                             * (0 = default 10) */
  int rx_priority;          /* 1..99: the io thread and LCM's own receive thread run SCHED_FIFO at this
                             * priority (real time: a chunk must not wait behind ordinary processes);
                             * 0 = they inherit the caller's scheduling */
} io_lcm_config_t;

typedef struct io_lcm io_lcm_t;

/* Create the lcm_t, open the log, subscribe, allocate the rings, start the thread. NULL + message in err. */
io_lcm_t *io_lcm_start(const io_lcm_config_t *cfg, char *err, size_t errlen);
/* cfg.rx_priority > 0: 0 if SCHED_FIFO was granted to the io and LCM receive threads, else the errno. */
int io_lcm_rx_fifo_errno(const io_lcm_t *io);
/* Drain what is queued, flush and close the log, stop the thread, free everything. */
void io_lcm_stop(io_lcm_t *io);

/* Loop side, for arm index a (0..narms-1, core order). */
const io_chunk_t *io_lcm_chunk_peek(io_lcm_t *io, int a);
void io_lcm_chunk_pop(io_lcm_t *io, int a);
/* The operator's command bits for arm a accepted since the last call (0 if none; *seq: the newest's seq). */
uint32_t io_lcm_operator_take(io_lcm_t *io, int a, int64_t *seq);
/* Queue an outbound message; 0 ok, -1 ring full (counted in io_lcm_out_dropped). With cfg.wait_when_full
 * (lockstep: simulated time may wait) a full ring is waited on instead, so the record never has gaps. */
int io_lcm_post(io_lcm_t *io, const io_out_t *m);
/* Record a chunk delivered to the core at `cycle` (a marker in the outbound ring keeps the log's order). */
int io_lcm_post_chunk_record(io_lcm_t *io, int64_t utime, int64_t cycle, const io_chunk_t *c);
int64_t io_lcm_out_dropped(io_lcm_t *io);
void io_lcm_rx_counts(io_lcm_t *io, io_rx_counts_t *out);
/* Block (up to timeout_ns) until arm a has a chunk queued; 1 if there is one. Lockstep sync inference only:
 * there the simulated clock waits for the policy by design. */
int io_lcm_chunk_wait(io_lcm_t *io, int a, int64_t timeout_ns);

/* Raw pre-check of an encoded tao_chunk_t before lcm's decoder allocates by its counts (exposed for the fuzzer). */
io_chunk_reason_t io_chunk_precheck(const void *buf, size_t len);

/* Loop side: the gain change queued for arm a (NULL if none), and its removal. */
const io_gains_t *io_lcm_gains_peek(io_lcm_t *io, int a);
void io_lcm_gains_pop(io_lcm_t *io, int a);
/* Gain changes received and queued, and those refused on form (not decodable, wrong arm, ring full). */
void io_lcm_gains_counts(io_lcm_t *io, int64_t *ok, int64_t *rejected);

/* Raw pre-check of an encoded tao_gains_t (its one string's length prefix must end the message): 0 or -1. */
int io_gains_precheck(const void *buf, size_t len);

#ifdef __cplusplus
}
#endif
#endif /* TAO_IO_LCM_H */
