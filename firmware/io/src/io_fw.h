/* io_fw.h — the firmware's parts, shared by its source files (the API is tao/io_loop.h):
 *   io_fw.c       options, start-up (config, cores, buses, LCM) and the safe shutdown
 *   io_cycle.c    one cycle of every arm: bus feedback -> record input -> core -> JOINT_CMD -> publishers
 *   io_drivers.c  the lockstep driver (the robot's SYNC is the clock) and the real-time driver (own deadlines)
 *   io_publish.c  what the loop posts to the io thread: record, telemetry, 30 Hz state, events, io stats
 *   io_reports.c  the bus as a safety contract: the robot's reports and watchdogs, the firmware's own reports
 * Every function here runs on the loop thread. */
#ifndef TAO_IO_FW_H
#define TAO_IO_FW_H

#include "tao/io_loop.h"
#include "tao_event_t.h" /* the event kinds: TAO_EVENT_T_KIND_* */

/* One cycle of every arm at `cycle` / core time t_us; fresh[a]: new feedback of arm a; late_ns: wake-up
 * lateness (real time; 0 in lockstep). */
void fw_cycle(fw_t *fw, int64_t cycle, int64_t t_us, const int fresh[IO_NARMS], int32_t late_ns);

/* An event (TAO_EVENT), also printed on stderr unless --quiet. arm -1: firmware-wide. */
void fw_post_event(fw_t *fw, int64_t utime, int64_t cycle, int arm, int kind, int from, int to, uint32_t faults,
                   const char *text);
/* The events of arm a's output: faults latched or cleared, mode changes. */
void fw_post_mode_events(fw_t *fw, int a, int64_t cycle, int64_t t_us);
/* The core's verdict on a gain change it was offered this cycle, on TAO_EVENT (a refusal with the reason). */
void fw_post_gains_event(fw_t *fw, int a, const io_gains_t *g, int64_t cycle, int64_t t_us);
/* The record of arm a's cycle (input, delivered chunk, gain change, output) and its telemetry sample. */
void fw_post_cycle(fw_t *fw, int a, const io_rec_input_t *rin, const tao_core_output_t *out, int64_t t_us,
                   int32_t step_ns, int32_t late_ns, const io_chunk_t *delivered, const io_gains_t *gains);
/* The 30 Hz observation of arm a; `request` asks the policy for a chunk (kept for re-sending). Returns request. */
int fw_post_state(fw_t *fw, int a, const io_rec_input_t *rin, const tao_core_output_t *out, int64_t t_us,
                  int request);
/* The robot's reports of arm a now (IO_ROBOT_* bits, for rec_input_t.joint_status), its heartbeat watchdog and,
 * in real time, its SYNC watchdog (both in cycles: IO_HB_TIMEOUT_CYCLES, IO_SYNC_TIMEOUT_CYCLES). */
uint32_t fw_robot_watch(fw_t *fw, int a, int64_t cycle);
/* HEARTBEAT_FW, FAULT_FW and ESTOP_FW of arm a after its cycle (when: g1_arm.dbc, can_proto/README.md). */
void fw_send_reports(fw_t *fw, int a, int64_t cycle, const io_rec_input_t *rin, const tao_core_output_t *out);

/* The io health (TAO_IO_STATS), at 1 Hz and at exit. */
void fw_post_stats(fw_t *fw, int64_t cycle, int64_t t_us);

#endif /* TAO_IO_FW_H */
