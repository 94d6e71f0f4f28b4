/* tao/safety.h — step 7 of the control cycle (ARCHITECTURE.md): limits on q_cmd, watchdogs, fault codes and the
 * mode machine (the input checks of step 1 raise these fault codes in core.c, where the inputs meet).
 *
 * Mode machine (values = tao.event_t.MODE_*; tao_mode_leave_init / tao_mode_update / tao_mode_fault):
 *   INIT  --first valid joint state (q_cmd := measured q)-->                      HOLD
 *   HOLD  --ENABLE set and a fresh chunk (age < chunk_stale_s)-->                 RUN
 *   RUN   --ENABLE cleared, or no valid chunk for chunk_stale_s (CHUNK_STALE)-->  HOLD
 *   any   --a fatal fault (TAO_FAULTS_FATAL)-->                                   FAULT
 *   FAULT --CLEAR_FAULT command on a cycle whose inputs raise no fatal fault-->   HOLD (never straight to RUN)
 *   (a robot that reports DISABLED joints counts as ENABLE cleared; its e-stop, faults, F/T sensor fault and a lost
 *   link are fatal faults: tao_robot_t)
 * No other edge exists, and a cycle takes at most one. HOLD -> RUN also needs the command at rest and a chunk to
 * resume onto. A fault reset never restarts motion: when ENABLE was set on the cycle that cleared the fault,
 * HOLD -> RUN waits until ENABLE has been cleared and set again (await_enable_edge).
 * HOLD and FAULT decelerate q_cmd at qdd_max to standstill and hold it (decelerate-and-hold); the reference in
 * execution becomes that hold, so RUN restarts with a minimum-jerk transition from where the arm stands.
 * FAULT with a robot stop latched (TAO_FAULTS_ROBOT_STOPPED): the robot holds the arm itself, so q_cmd follows the
 * measured q (clamped to [q_min, q_max], qd_cmd = 0) on every cycle with valid joints: the command is where the
 * frozen arm is, and no release or reset of the robot can make the arm jump towards an old command.
 * Rejected inputs (NaN/Inf, out of range, wrong sizes, time going backwards) never reach q_cmd: the cycle
 * decelerates from the last valid command instead.
 *
 * Limits on q_cmd in every mode but INIT (bits in output.limits): acceleration |dq_k - dq_{k-1}| <= qdd_max dt^2,
 * then velocity |dq_k| <= qd_max dt, then position q_min <= q_cmd <= q_max (position wins at the boundary).
 */
#ifndef TAO_SAFETY_H
#define TAO_SAFETY_H

#include <stdint.h>

#include "tao/kin.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Fault bits (output.faults: raised this cycle). Each has a counter (output.fault_count[bit]). */
typedef enum {
  TAO_FAULT_JOINT_NONFINITE = 1u << 0,  /* measured q/qd/tau NaN or Inf             (fatal) */
  TAO_FAULT_JOINT_SIZE = 1u << 1,       /* joint state num_joints != 7              (fatal) */
  TAO_FAULT_JOINT_RANGE = 1u << 2,      /* measured q outside limits + margin, or |qd| above 1.25x the URDF
                                         * velocity limit (the commands stay within qd_max <= it)    (fatal) */
  TAO_FAULT_WRENCH_NONFINITE = 1u << 3, /* raw wrench NaN or Inf                   (fatal) */
  TAO_FAULT_WRENCH_LIMIT = 1u << 4,     /* compensated |f| or |tau| above limit     (fatal) */
  TAO_FAULT_TIME = 1u << 5,             /* t_us not increasing, or cycle not increasing (fatal) */
  TAO_FAULT_FEEDBACK_LOST = 1u << 6,    /* no fresh feedback for feedback_timeout_s (bus silence) (fatal) */
  TAO_FAULT_KINEMATICS = 1u << 7,       /* kinematics rejected its input            (fatal) */
  TAO_FAULT_CHUNK_INVALID = 1u << 8,    /* chunk sizes/NaN/range: rejected, counted */
  TAO_FAULT_CHUNK_ORDER = 1u << 9,      /* chunk seq/t_obs not increasing or t_obs in the future: rejected */
  TAO_FAULT_CHUNK_LATE = 1u << 10,      /* every frame of the chunk already in the past: rejected */
  TAO_FAULT_CHUNK_STALE = 1u << 11,     /* no valid chunk for chunk_stale_s: RUN -> HOLD */
  TAO_FAULT_REZERO_REJECTED = 1u << 12, /* re-zero commanded in contact (or during a blend): ignored */
  TAO_FAULT_CYCLE_SKIPPED = 1u << 13,   /* cycle index jumped by more than 1 (overrun upstream): counted */
  TAO_FAULT_COMMAND_INVALID = 1u << 14, /* unknown command bits: ignored, counted */
  /* The robot's own reports (input.robot, tao_robot_t below): the bus as a safety contract (can_proto/README.md). */
  TAO_FAULT_ROBOT_ESTOP = 1u << 15,     /* the robot reports an e-stop (ESTOP_ROBOT active)  (fatal; follow) */
  TAO_FAULT_ROBOT_FAULT = 1u << 16,     /* the robot reports a fault (FAULT_ROBOT, a STATUS_Jn FAULT, an unknown
                                         * robot bit)                                      (fatal; follow) */
  TAO_FAULT_FT_SENSOR = 1u << 17,       /* the wrench frame says sensor fault or not valid  (fatal) */
  TAO_FAULT_ROBOT_LINK = 1u << 18,      /* the robot's heartbeat (or, in real time, its SYNC) is overdue (fatal) */
  TAO_FAULT_GAINS_REJECTED = 1u << 19,  /* online gain change out of bounds / order / ramp: refused whole (gains.h) */
} tao_fault_t;
#define TAO_FAULT_COUNT 20      /* fault bits, all counted */
#define TAO_FAULT_COUNT_CORE 15 /* the first ones, counted in output.fault_count (the layout older records have) */
#define TAO_FAULT_COUNT_EXT 5   /* = TAO_FAULT_COUNT - TAO_FAULT_COUNT_CORE: bits 15.. (the robot's, gain refusals),
                                 * counted in output.fault_count_ext (a literal: the cffi binding's cdef) */
#define TAO_FAULTS_FATAL                                                                                 \
  (TAO_FAULT_JOINT_NONFINITE | TAO_FAULT_JOINT_SIZE | TAO_FAULT_JOINT_RANGE | TAO_FAULT_WRENCH_NONFINITE | \
   TAO_FAULT_WRENCH_LIMIT | TAO_FAULT_TIME | TAO_FAULT_FEEDBACK_LOST | TAO_FAULT_KINEMATICS |             \
   TAO_FAULT_ROBOT_ESTOP | TAO_FAULT_ROBOT_FAULT | TAO_FAULT_FT_SENSOR | TAO_FAULT_ROBOT_LINK)
/* Latched faults during which the robot has stopped the arm itself: the command follows the measured q (so the
 * command is where the arm is, and a release cannot make it jump) instead of decelerating on its own. */
#define TAO_FAULTS_ROBOT_STOPPED (TAO_FAULT_ROBOT_ESTOP | TAO_FAULT_ROBOT_FAULT)

/* What the robot said about itself this cycle (input.robot), decoded from the bus by the I/O layer (levels: each
 * holds until the robot reports otherwise). Reactions (the mode machine, core.c): ESTOP, FAULT, FT_FAULT and
 * LINK_LOST raise the fatal faults above; DISABLED (a servo that does not track) keeps the arm out of RUN, like
 * ENABLE cleared; SYNC_GAP is no fault: the command of that cycle is the last one (its velocity zero), because the
 * robot keeps applying the last command it took, so the next command it takes steps from that one by no more than
 * the limiter's bound (a short real-time silence, below the SYNC watchdog). An unknown bit is a ROBOT_FAULT. */
typedef enum {
  TAO_ROBOT_ESTOP = 1u << 0,     /* ESTOP_ROBOT active */
  TAO_ROBOT_FAULT = 1u << 1,     /* FAULT_ROBOT with a non-zero active mask, or a STATUS_Jn = FAULT */
  TAO_ROBOT_DISABLED = 1u << 2,  /* a STATUS_Jn = DISABLED */
  TAO_ROBOT_FT_FAULT = 1u << 3,  /* the newest WRENCH: FT_STATUS bit 2 (sensor fault) set or bit 0 (valid) clear */
  TAO_ROBOT_LINK_LOST = 1u << 4, /* the I/O layer's heartbeat or real-time SYNC watchdog expired (counted in cycles) */
  TAO_ROBOT_SYNC_GAP = 1u << 5,  /* real time: no new SYNC since the last cycle, so this cycle's command carries a
                                  * stale cycle and the robot drops it (can_proto/README.md): the command holds */
} tao_robot_t;
#define TAO_ROBOT_ALL 0x3fu

/* Modes (= tao.event_t.MODE_*); the transitions are the table at the top. */
typedef enum { TAO_MODE_INIT = 0, TAO_MODE_HOLD = 1, TAO_MODE_RUN = 2, TAO_MODE_FAULT = 3 } tao_mode_t;

/* Mode name for logs ("RUN"), "?" for an unknown value. */
const char *tao_mode_name(int32_t mode);

/* The mode machine's state (one per arm, in tao_core_t). */
typedef struct {
  int32_t mode;            /* tao_mode_t */
  uint32_t faults_latched; /* fatal bits that put the arm in FAULT (kept until cleared) */
  int32_t await_enable_edge; /* 1 after a fault was cleared with ENABLE set: RUN needs ENABLE cleared first */
} tao_safety_mode_t;

/* What one cycle brings the mode machine, gathered after the input checks, F/T compensation and the chunk offer. */
typedef struct {
  uint32_t faults;     /* tao_fault_t bits raised so far this cycle */
  int32_t enable;      /* the ENABLE command (a level), cleared while the robot reports DISABLED joints */
  int32_t clear_fault; /* the CLEAR_FAULT command, this cycle */
  int32_t chunk_fresh; /* a valid chunk was accepted less than chunk_stale_s ago */
  int32_t can_resume;  /* the reference processing holds a chunk to run onto (tao_refproc_resume succeeds) */
  const double *qd_cmd; /* the last command's velocity [rad/s] (TAO_KIN_NJ): RUN starts only from rest (exactly 0) */
} tao_mode_event_t;

/* INIT -> HOLD when the cycle brings the first valid sample (inputs accepted and fresh feedback). Returns 1 when
 * this call left INIT, 0 when the machine stays in INIT (call it only in INIT). */
int tao_mode_leave_init(tao_safety_mode_t *m, int valid_sample);

/* The transition between HOLD, RUN and FAULT of one cycle (at most one): a fatal fault -> FAULT (latched); else
 * FAULT with CLEAR_FAULT -> HOLD; RUN without ENABLE or a fresh chunk -> HOLD (CHUNK_STALE when the chunk is
 * stale); HOLD with ENABLE (given anew after a fault reset), a fresh chunk, the command at rest and a chunk to
 * resume onto -> RUN. Returns the fault bits the machine raises itself (CHUNK_STALE). */
uint32_t tao_mode_update(tao_safety_mode_t *m, const tao_mode_event_t *ev);

/* A fatal fault found later in the cycle (the law's kinematics): latch it and go to FAULT. */
void tao_mode_fault(tao_safety_mode_t *m, uint32_t fatal);

/* Limiter bits (output.limits): which limit shaped q_cmd this cycle. */
typedef enum {
  TAO_LIMIT_POSITION = 1u << 0,
  TAO_LIMIT_VELOCITY = 1u << 1,
  TAO_LIMIT_ACCELERATION = 1u << 2,
} tao_limit_t;

typedef struct {
  double q_min[TAO_KIN_NJ];   /* command position limits [rad], inside the URDF limits */
  double q_max[TAO_KIN_NJ];   /* [rad] */
  double qd_max[TAO_KIN_NJ];  /* command velocity limits [rad/s], 0 < qd_max <= URDF velocity */
  double qdd_max[TAO_KIN_NJ]; /* command acceleration limits [rad/s^2], > 0 */
  double q_meas_margin;       /* measured q may exceed [q_min, q_max] by this before JOINT_RANGE [rad], >= 0 */
  double force_max;           /* |f| of the compensated wrench above this -> WRENCH_LIMIT [N], > 0 */
  double torque_max;          /* |tau| of the compensated wrench above this -> WRENCH_LIMIT [Nm], > 0 */
  double chunk_stale_s;       /* RUN -> HOLD after this long without a valid chunk [s], > 0 */
  double feedback_timeout_s;  /* FEEDBACK_LOST after this long without fresh feedback [s], >= dt */
} tao_safety_params_t;

/* Fault name for logs ("JOINT_NONFINITE"), "?" for an unknown bit. */
const char *tao_fault_name(uint32_t bit);

/* Writes "NAME|NAME" of all set bits into buf (always NUL-terminated); returns buf. */
char *tao_fault_string(uint32_t faults, char *buf, uint32_t len);

/* The q_cmd limiter: shapes q_des [rad] into q_cmd given the last two commands; returns tao_limit_t bits. */
uint32_t tao_safety_limit(const tao_safety_params_t *p, double dt_s, const double q_cmd_prev[TAO_KIN_NJ],
                          const double qd_cmd_prev[TAO_KIN_NJ], const double q_des[TAO_KIN_NJ],
                          double q_cmd[TAO_KIN_NJ]);

/* Decelerate-and-hold: the next command from the last one and its velocity, braking at qdd_max. */
void tao_safety_decelerate(const tao_safety_params_t *p, double dt_s, const double q_cmd_prev[TAO_KIN_NJ],
                           const double qd_cmd_prev[TAO_KIN_NJ], double q_cmd[TAO_KIN_NJ]);

#ifdef __cplusplus
}
#endif
#endif /* TAO_SAFETY_H */
