/* tao/core.h — the TAO-Force control core for one arm: the paper's contact-gated fast-slow controller
 * (Algorithm 1) as a pure, deterministic C11 step function, called once per control period (1 ms).
 *
 *   tao_core_init(core, params)            once; the caller owns the memory (static, stack or heap)
 *   tao_core_step(core, &input, &output)   every cycle: no I/O, no clock, no allocation, no globals
 *
 * One cycle, in the order of the data; the numbers are ARCHITECTURE.md's steps of "The control cycle":
 *   1 input checks (time, commands, joints, wrench) and the feedback watchdog -> 2 ftcomp: FK(q), raw wrench
 *   -> F_ext -> 3 the chunk offered to refproc (form, limits, order, lateness) -> the mode machine (safety.c)
 *   -> 3 reference q_pos(t), F_d(t) -> RUN: 4 gate g = [p_c >= eta] -> g ? 5 admittance (e), target pose, DLS IK,
 *      q_cmd_prev + dt qd : 6 q_pos (+ w(s) residual after contact) -> 7 limiter -> q_cmd
 *   HOLD / FAULT: 7 decelerate and hold (FAULT with a robot stop: follow the measured q) -> the output (step 8, the joint command on the bus, is the caller's).
 *   Beside the joints, the chunk's gripper column: 3 reference -> 7 clamp and rate limit, or hold (gripper.h).
 * The admittance Jacobian and the IK use q_cmd_prev (what the position-controlled arm was told), the F/T
 * sensor orientation uses the measured q (the tool's weight acts on the real arm).
 * Same params and same input sequence -> bit-identical outputs (same binary). Two arms = two tao_core_t.
 * Time: t_us is the core's time base (firmware time, lockstep or real time); chunk times use the same base.
 */
#ifndef TAO_CORE_H
#define TAO_CORE_H

#include <stddef.h>
#include <stdint.h>

#include "tao/admittance.h"
#include "tao/ftcomp.h"
#include "tao/gains.h"
#include "tao/gate.h"
#include "tao/gripper.h"
#include "tao/kin.h"
#include "tao/refproc.h"
#include "tao/safety.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TAO_CORE_NJ TAO_KIN_NJ

/* Operator command bits (input.commands; tao.rec_input_t.commands). ENABLE is a level, the others act on
 * the cycle they are set (the I/O layer delivers each request once). */
typedef enum {
  TAO_CMD_ENABLE = 1u << 0,      /* level: 1 = run the policy's references when possible, 0 = hold */
  TAO_CMD_REZERO = 1u << 1,      /* re-capture the F/T bias (only out of contact; else REZERO_REJECTED) */
  TAO_CMD_CLEAR_FAULT = 1u << 2, /* FAULT -> HOLD if this cycle raises no fatal fault */
} tao_cmd_t;
#define TAO_CMD_ALL (TAO_CMD_ENABLE | TAO_CMD_REZERO | TAO_CMD_CLEAR_FAULT)

/* Everything of one arm that is a parameter (filled by the config loader, tao/config.h). */
typedef struct {
  double dt;                          /* control period [s], 1e-4..1e-2 (1 kHz: 0.001) */
  tao_arm_t arm;
  tao_tool_t tool;                    /* selects the tool frame from the URDF */
  tao_frame_t ctrl_frame;             /* controller point (TAO_FRAME_TOOL: the tool centre point) */
  tao_ftcomp_params_t ftcomp;
  tao_admittance_params_t admittance;
  tao_gate_params_t gate;
  tao_refproc_params_t refproc;
  tao_safety_params_t safety;
  tao_kin_dls_params_t dls;           /* velocity IK (kin.h) */
} tao_core_params_t;

/* Measured joint state of one arm, as the I/O layer decoded it. */
typedef struct {
  int32_t num_joints;         /* must be TAO_CORE_NJ */
  double q[TAO_CORE_NJ];      /* joint position [rad] */
  double qd[TAO_CORE_NJ];     /* joint velocity [rad/s] */
  double tau[TAO_CORE_NJ];    /* joint torque [Nm] (telemetry, not used by the law) */
} tao_joint_state_t;

/* The input of one cycle. */
typedef struct {
  int64_t cycle;                  /* cycle index, +1 per step (a jump counts CYCLE_SKIPPED) */
  int64_t t_us;                   /* core time of this cycle [us], strictly increasing */
  tao_joint_state_t joints;
  double wrench_raw[6];           /* raw wrist F/T, sensor frame: force [N] x,y,z, torque [Nm] x,y,z */
  int32_t feedback_fresh;         /* 1 if new, E2E-valid joint and wrench frames arrived for this cycle */
  uint32_t commands;              /* TAO_CMD_* bits */
  uint32_t robot;                 /* tao_robot_t bits: what the robot reported about itself (safety.h) */
  const tao_core_chunk_t *chunk;  /* a chunk that arrived since the last cycle, or NULL; read during the call only */
  const tao_core_gains_t *gains;  /* an online gain change that arrived since the last cycle, or NULL (gains.h);
                                   * read during the call only */
  double gripper_opening;         /* measured gripper opening [m] (the newest GRIPPER_STATE) */
  int32_t gripper_fresh;          /* 1 if a new, valid gripper state arrived for this cycle (the command starts at
                                   * the first one) */
} tao_core_input_t;

/* Per-cycle telemetry (not needed to drive the arm; for tuning, plots and logs). */
typedef struct {
  double q_pos[TAO_CORE_NJ];      /* nominal joint reference q_pos(t) [rad] */
  double qd_pos[TAO_CORE_NJ];     /* its velocity [rad/s] */
  double wrench_d[6];             /* desired wrench F_d(t), controller frame [N, Nm] */
  double adm_e[6];                /* admittance offset x - x_d [m, rad] */
  double adm_e_dot[6];            /* its rate [m/s, rad/s] */
  double x_cmd[6];                /* controller point of FK(q_cmd): position [m], rotation vector [rad] */
  double ik_sigma_min;            /* smallest singular value of J at q_cmd_prev [-] (contact only, else 0) */
  double ik_lambda;               /* DLS damping used [-] */
  double p_contact;               /* p_c of the chunk in execution [-] */
  double chunk_age_s;             /* time since the last accepted chunk [s] (-1 before the first) */
  int64_t chunk_seq;              /* seq of the chunk in execution (-1 before the first) */
  int32_t frames_skipped;         /* frames of that chunk already in the past on arrival */
  int32_t chunk_result;           /* tao_refproc_result_t of a chunk offered this cycle, -1 if none */
  uint32_t adm_saturated;         /* admittance saturation bits (admittance.h) */
  uint32_t rezero_count;          /* completed F/T re-zeros */
  int32_t rezero_active;          /* 1 while a re-zero is averaging */
  /* Appended last (the record compares older logs over their shorter layout: keep new fields at the end). */
  tao_pose_t T_tool;              /* tool centre point at the measured q, base frame (R row-major [-], p [m]): the
                                   * tool pose of the 30 Hz observation; zeros when q is not finite */
  int32_t gains_result;           /* tao_gains_result_t of a gain change offered this cycle, -1 if none */
  int64_t gains_seq;              /* seq of the last accepted gain change (-1 before the first) */
  double gains_ramp_s;            /* its ramp phase [0, 1] (1 = the gains in force are its values) */
} tao_core_telemetry_t;

/* The output of one cycle. */
typedef struct {
  int64_t cycle;                  /* echo of input.cycle */
  int64_t t_us;                   /* echo of input.t_us [us] */
  double q_cmd[TAO_CORE_NJ];      /* joint position command [rad] (INIT: 0, do not send) */
  double qd_cmd[TAO_CORE_NJ];     /* (q_cmd - q_cmd_prev) / dt [rad/s] */
  int32_t mode;                   /* tao_mode_t */
  uint32_t faults;                /* tao_fault_t bits raised this cycle */
  uint32_t faults_latched;        /* fatal bits that put the core in FAULT (kept until cleared) */
  uint32_t limits;                /* tao_limit_t bits that shaped q_cmd this cycle */
  double wrench_ext[6];           /* compensated external wrench F_ext, controller frame [N, Nm] */
  int32_t gate;                   /* g: 1 = contact (admittance), 0 = position */
  int32_t blending;               /* b_f: 1 while the post-contact residual is removed */
  double blend_s;                 /* s in [0, 1] (1 when no blend runs) */
  uint32_t fault_count[TAO_FAULT_COUNT_CORE]; /* cycles on which each fault bit was raised, since init */
  tao_core_telemetry_t tel;
  /* Appended last (older records end before this): */
  uint32_t fault_count_ext[TAO_FAULT_COUNT_EXT]; /* the same for bits 15.. (the robot's faults, gain refusals) */
  uint32_t robot;                 /* echo of input.robot */
  int32_t robot_stopped;          /* 1 while q_cmd follows the measured q (FAULT with a robot stop latched) */
  double gripper_cmd;             /* opening command [m] (tao/gripper.h; meaningful when gripper_mode != NONE) */
  double gripper_ref;             /* the chunk's column at t, clamped to the gripper's range [m] */
  int32_t gripper_mode;           /* tao_gripper_mode_t: none (no command yet), follow, hold */
  int32_t gripper_limited;        /* 1: the rate limit shaped gripper_cmd this cycle */
} tao_core_output_t;

/* The whole state of one arm's core. A plain value: copy it, put it in static memory, hash it. */
typedef struct {
  tao_core_params_t p;
  tao_kin_chain_t chain;
  tao_ftcomp_state_t ftcomp;
  tao_admittance_state_t adm;
  tao_gate_state_t gate;
  tao_refproc_state_t ref;
  tao_gains_state_t gains;        /* online gain changes: p.admittance M, D, K and p.gate eta, blend_time follow it */
  tao_gripper_state_t grip;
  /* States */
  tao_safety_mode_t modes;        /* the mode machine (safety.h) */
  int32_t have_cycle;             /* 0 before the first step */
  int64_t last_cycle;
  int64_t last_t_us;
  int64_t last_chunk_t_us;        /* core time the last chunk was accepted [us] */
  int32_t have_chunk;
  double p_contact;               /* [-] */
  int64_t last_feedback_t_us;     /* [us] */
  double q_cmd[TAO_CORE_NJ];      /* last command [rad] */
  tao_pose_t T_cmd;               /* controller point at q_cmd (FK): the output's x_cmd, then the next contact step */
  int32_t T_cmd_valid;            /* 1 while T_cmd is FK of the current q_cmd */
  double qd_cmd[TAO_CORE_NJ];     /* its velocity [rad/s] */
  double wrench_ext[6];           /* last compensated wrench [N, Nm] */
  uint32_t fault_count[TAO_FAULT_COUNT];
} tao_core_t;

/* Validate every parameter against its allowed range (and the URDF limits of the arm). 0 when valid; else
 * -1 and a message naming the first bad field as "<section>.<field>[i] = value: allowed <range>". */
int tao_core_params_check(const tao_core_params_t *p, char *msg, size_t msg_len);

/* Initialise `core` (validates params first). 0 on success, -1 on invalid params (msg as above). */
int tao_core_init(tao_core_t *core, const tao_core_params_t *p, char *msg, size_t msg_len);

/* Would `g` be accepted as the next gain change? tao_gains_result_t; on a refusal msg (if given) names why, with
 * the config loader's words for a value out of range ("admittance.D[2] = -5: allowed (0, 1e+06]"). The step
 * calls it (msg NULL) for in->gains; the I/O layer calls it again to word the event of a refusal. */
int tao_core_gains_check(const tao_core_t *core, const tao_core_gains_t *g, char *msg, size_t msg_len);

/* One control cycle. Never fails: bad input is a fault code in `out`. Returns out->mode. */
int tao_core_step(tao_core_t *core, const tao_core_input_t *in, tao_core_output_t *out);

/* sizeof(tao_core_t), sizeof(tao_core_output_t)... for bindings that allocate opaque memory. */
size_t tao_core_sizeof(void);
size_t tao_core_output_sizeof(void);

#ifdef __cplusplus
}
#endif
#endif /* TAO_CORE_H */
