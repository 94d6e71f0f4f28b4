/* tao/gripper.h — the gripper stream of the chunk (issue 15): step 3's reference processing and step 7's limits
 * for the parallel gripper's opening, beside the joints' (refproc.h, safety.h).
 *
 *   reference  the chunk's gripper column (the opening target of frame k [m], 0 = closed) on the chunk's own
 *              timeline (frame k at t_obs + k * frame_period, as the force timeline of refproc.h), linearly
 *              interpolated at 1 kHz; held at frame 0 before it and at the last frame after it
 *   limits     clamped to [0, opening_max] and rate-limited to rate_max (the fingers' speed: both figures are the
 *              URDF's, from the kinematics table, tao_kin_chain_t.gripper), so a step in the column becomes a ramp
 *   watchdog   out of RUN (HOLD, FAULT: among them the stale-chunk watchdog's RUN -> HOLD) or on a cycle whose
 *              input the core rejects, the command holds its last value: the last safe opening (a held object
 *              stays held, an open gripper stays open)
 * The command starts where the fingers are: at the first finite measured opening (tao_gripper_start, at INIT ->
 * HOLD, or at the first valid gripper feedback after it); until then there is no command (the I/O layer sends the
 * drive HOLD). The column's form (finite, within 0 .. TAO_CHUNK_GRIPPER_MAX_M) is tao_core_chunk_check()'s, for
 * every arm; a frame beyond this arm's opening_max is refused by tao_gripper_check() (the core raises
 * CHUNK_INVALID, as for a joint target beyond its limits). A tool without a gripper has opening_max = 0: its
 * column is only form-checked, the command stays 0. Pure, no I/O, no allocation, all state in the struct. */
#ifndef TAO_GRIPPER_H
#define TAO_GRIPPER_H

#include <stdint.h>

#include "tao/refproc.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  double opening_max; /* largest opening [m] (tao_kin_chain_t.gripper.opening_max; 0 = no gripper) */
  double rate_max;    /* opening rate limit [m/s] (tao_kin_chain_t.gripper.rate_max) */
} tao_gripper_params_t;

typedef enum {
  TAO_GRIPPER_NONE = 0,   /* no command yet: no valid measured opening to start from */
  TAO_GRIPPER_FOLLOW = 1, /* following the chunk's column */
  TAO_GRIPPER_HOLD = 2,   /* holding the last command */
} tao_gripper_mode_t;

typedef struct {
  tao_gripper_params_t p;
  double dt;                                /* control period [s] */
  /* States */
  int32_t started;                          /* 1 once the command started from a measured opening */
  int32_t has_ref;                          /* 1 once a chunk brought a column */
  int64_t t_obs_us;                         /* the column's timeline: frame 0 at t_obs_us, */
  int32_t period_us, num;                   /* num frames period_us apart */
  double frames[TAO_CHUNK_MAX_FRAMES];      /* [m] */
  double cmd;                               /* the command [m] */
  double ref;                               /* the column at the last step's time [m] */
  int32_t limited;                          /* 1: the rate limit shaped the last step's command */
} tao_gripper_state_t;

void tao_gripper_init(tao_gripper_state_t *s, const tao_gripper_params_t *p, double dt_s);
/* The command starts at the measured opening [m] (clamped to [0, opening_max]); a non-finite value is no start. */
void tao_gripper_start(tao_gripper_state_t *s, double opening_m);
/* 0 if chunk c's column fits this arm's gripper (every frame <= opening_max, or the arm has none); else -1. */
int tao_gripper_check(const tao_gripper_state_t *s, const tao_core_chunk_t *c);
/* An accepted chunk's column becomes the reference. */
void tao_gripper_offer(tao_gripper_state_t *s, const tao_core_chunk_t *c);
/* One cycle at core time t_us: follow = the core runs its law this cycle (RUN on valid inputs). Returns the mode. */
tao_gripper_mode_t tao_gripper_step(tao_gripper_state_t *s, int64_t t_us, int follow);

#ifdef __cplusplus
}
#endif
#endif /* TAO_GRIPPER_H */
