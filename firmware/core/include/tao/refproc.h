/* tao/refproc.h — step 3 of the control cycle (ARCHITECTURE.md): reference processing (paper Sec. IV-D,
 * "Reference processing"; VLA-RAIL).
 *
 * Action processor: each accepted chunk's joint targets are fitted by a least-squares polynomial per joint
 * (normalized time, degree poly_degree) over the frames that are still ahead of the consumption time, plus
 * one anchor frame behind it. Frame k of a chunk belongs to time t_obs + k * frame_period (frame 0 = the
 * observation the chunk was computed from), so frames already in the past when the chunk arrives are skipped.
 * The polynomial is sampled on a global grid at ref_rate_hz (267 Hz: the joint reference) and the 1 kHz
 * value is the cubic Hermite interpolation between the two grid samples around t (values and slopes from
 * the reference), so q_pos is C1 and its acceleration stays bounded across grid points.
 * A new chunk does not jump: from the next grid point t0 on, a minimum-jerk (quintic) transition of length
 * transition_time runs from the state (q, qd, qdd) of the reference in execution at t0 to the state of the
 * new polynomial at t0 + T: position, velocity and acceleration are continuous at both ends. T is
 * transition_time, stretched only when the transition's own peak velocity or acceleration would break the joint
 * limits (tao_refproc_set_limits; transition_peaks = 1, config refproc.transition_limit = "peaks"): a chunk stream
 * that moves fast but within them is followed, not slowed down. (transition_peaks = 0, "jump", the default of a
 * config without the key, is the older bound: it stretched fast streams, and the records made with it replay so.)
 *
 * Force processor: the desired wrench of a frame k is mapped onto the force timeline by the frame's time
 * (action index k <-> t_obs + k * frame_period), linearly interpolated between frames, sampled on the same
 * 267 Hz grid and linearly interpolated at 1 kHz. The start of a new force chunk is blended against the force
 * reference in execution: F = (1 - w) F_exec(t0) + w F_new(t), w the quintic smoothstep over force_blend_time.
 */
#ifndef TAO_REFPROC_H
#define TAO_REFPROC_H

#include <stdint.h>

#include "tao/kin.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TAO_CHUNK_MAX_FRAMES 64          /* = tao.chunk_t.MAX_FRAMES */
#define TAO_CHUNK_PERIOD_MIN_US 1000     /* frame period bounds [us]: one control period at 1 kHz ... */
#define TAO_CHUNK_PERIOD_MAX_US 1000000  /* ... to 1 s (above it a 30 Hz chunk is a unit error, ms for us) */
#define TAO_CHUNK_GRIPPER_MAX_M 0.2      /* gripper column bound [m]: no gripper of this arm opens wider (the G1's
                                          * 0.10 m); beyond is a unit error (mm for m). An arm's own limit: gripper.h */
#define TAO_REFPROC_MAX_DEGREE 7

/* One policy prediction for one arm (paper eq. 3), as the core consumes it. The firmware's I/O decodes the
 * LCM tao.chunk_t once into this struct, inside its envelope (io_chunk_t: publish/receive times, arm, model),
 * and hands the core a pointer to it. */
typedef struct {
  int64_t seq;              /* per-arm sequence number, strictly increasing */
  int64_t t_obs_us;         /* core time of the observation it was computed from [us] (frame 0) */
  int64_t obs_cycle;        /* core cycle of that observation (informational; alignment uses t_obs_us) */
  int32_t frame_period_us;  /* frame spacing [us], 33333 for 30 Hz; TAO_CHUNK_PERIOD_MIN_US..MAX_US */
  int32_t num_frames;       /* K, 1..TAO_CHUNK_MAX_FRAMES */
  int32_t num_joints;       /* must be TAO_KIN_NJ */
  double q_target[TAO_CHUNK_MAX_FRAMES][TAO_KIN_NJ]; /* nominal joint targets of frame k [rad] */
  double wrench_d[TAO_CHUNK_MAX_FRAMES][6];         /* desired wrench of frame k, controller frame [N, Nm] */
  double p_contact;         /* contact probability p_c [-], 0..1 */
  double gripper[TAO_CHUNK_MAX_FRAMES];             /* gripper opening target of frame k [m] (tao/gripper.h) */
} tao_core_chunk_t;

/* What is wrong with a chunk's form, first failure in this order. */
typedef enum {
  TAO_CORE_CHUNK_OK = 0,
  TAO_CORE_CHUNK_BAD_SIZE,      /* num_joints != TAO_KIN_NJ, num_frames outside 1..TAO_CHUNK_MAX_FRAMES */
  TAO_CORE_CHUNK_BAD_NONFINITE, /* NaN or Inf in p_contact, a target, a wrench or a gripper opening of frames 0..K-1 */
  TAO_CORE_CHUNK_BAD_RANGE,     /* p_contact outside [0, 1], frame period outside [TAO_CHUNK_PERIOD_MIN_US, MAX_US],
                                 * a gripper opening outside [0, TAO_CHUNK_GRIPPER_MAX_M] */
} tao_core_chunk_check_t;

/* The one check of a chunk's form (independent of the arm's configuration): the firmware's io thread rejects
 * and counts by it, and tao_refproc_offer() refuses what fails it. Reads frames 0..K-1 only once K is valid. */
tao_core_chunk_check_t tao_core_chunk_check(const tao_core_chunk_t *c);

typedef struct {
  double ref_rate_hz;        /* joint/force reference grid rate [Hz] (267), 1/dt/20 <= rate <= 1/dt */
  uint32_t poly_degree;      /* fitting polynomial degree [-], 1..TAO_REFPROC_MAX_DEGREE */
  double transition_time;    /* minimum-jerk transition to a new chunk [s], > 0 */
  double force_blend_time;   /* blend of a new force chunk against the force in execution [s], > 0 */
  int32_t transition_peaks;  /* 1: a transition is stretched only when its own peaks break the limits ("peaks");
                              * 0: when the move, counted as a jump, would ("jump": records before issue 13) */
} tao_refproc_params_t;

/* The joint reference: the last accepted chunk's polynomial, the transition onto it, or a hold. */
typedef struct {
  int32_t follow;                                    /* 0 = hold q_hold (HOLD/FAULT modes), 1 = follow the chunk */
  double q_hold[TAO_KIN_NJ];                         /* [rad] */
  int32_t poly_valid;                                /* 1 once a chunk was accepted */
  double t_start, t_end;                             /* polynomial window [s] since epoch; held beyond it */
  double coef[TAO_KIN_NJ][TAO_REFPROC_MAX_DEGREE + 1]; /* in u = 2 (t - t_start)/(t_end - t_start) - 1 */
  int32_t degree;
  int32_t in_transition;
  double tr_t0, tr_T;                                /* transition start (a grid point) [s] and length [s] */
  double tr_coef[TAO_KIN_NJ][6];                     /* quintic in tau = (t - tr_t0)/tr_T [rad] */
  double pre_t;                                      /* grid point before tr_t0 [s] and the reference there, */
  double pre_q[TAO_KIN_NJ], pre_qd[TAO_KIN_NJ];      /* kept so the 1 kHz interpolation up to tr_t0 is unchanged */
} tao_refproc_joint_ref_t;

typedef struct {
  tao_refproc_params_t p;
  double dt;                 /* [s] */
  double T_grid;             /* 1 / ref_rate_hz [s] */
  /* States */
  tao_refproc_joint_ref_t ref;
  int32_t has_force;         /* 0 until a chunk brought a force reference (F_d = 0 before) */
  double f_t_obs;            /* force timeline origin [s] */
  double f_period;           /* [s] */
  int32_t f_num;             /* frames */
  double f_frames[TAO_CHUNK_MAX_FRAMES][6];
  double f_blend_t0;         /* [s] */
  double f_blend_start[6];   /* force in execution at the blend start [N, Nm] */
  int32_t f_blending;
  int64_t last_seq;          /* -1 before the first chunk */
  int64_t last_t_obs_us;
  int32_t frames_skipped;    /* frames of the last accepted chunk already in the past on arrival */
  double qd_max[TAO_KIN_NJ];  /* joint limits the transitions respect [rad/s] (0 = none) */
  double qdd_max[TAO_KIN_NJ]; /* [rad/s^2] (0 = none) */
  double last_transition_T;   /* length of the last transition [s] (>= transition_time) */
  int64_t epoch_us;           /* core time that internal seconds count from [us] */
} tao_refproc_state_t;

/* Result of offering a chunk. */
typedef enum {
  TAO_REFPROC_ACCEPTED = 0,
  TAO_REFPROC_REJECT_INVALID = 1, /* tao_core_chunk_check() fails, or a target outside the joint limits */
  TAO_REFPROC_REJECT_ORDER = 2,   /* seq not increasing, or t_obs going backwards / in the future */
  TAO_REFPROC_REJECT_LATE = 3,    /* every frame already in the past */
} tao_refproc_result_t;

int tao_refproc_init(tao_refproc_state_t *s, const tao_refproc_params_t *p, double dt_s);

/* Joint velocity/acceleration limits [rad/s], [rad/s^2] the minimum-jerk transitions must respect: a transition
 * is stretched beyond transition_time when its peaks (sampled on the quintic itself, 5 % margin) exceed them, or
 * exceed its end states' where the chunk itself is beyond them. */
void tao_refproc_set_limits(tao_refproc_state_t *s, const double qd_max[TAO_KIN_NJ],
                            const double qdd_max[TAO_KIN_NJ]);

/* Internal times are seconds since epoch_us (the core sets its first cycle's time); default 0. */
void tao_refproc_set_epoch(tao_refproc_state_t *s, int64_t epoch_us);

/* Make the reference in execution a hold at q [rad] (HOLD and FAULT modes); the chunk polynomial is kept. */
void tao_refproc_hold(tao_refproc_state_t *s, const double q[TAO_KIN_NJ]);

/* Leave the hold at core time t_us: a minimum-jerk transition from (q_hold, 0, 0) onto the chunk polynomial,
 * starting at the next grid point. Returns 0, or -1 (and stays holding) when no chunk was accepted yet. */
int tao_refproc_resume(tao_refproc_state_t *s, int64_t t_us);

/* Offer a chunk at core time t_us. On TAO_REFPROC_ACCEPTED the polynomial is replaced and, when following,
 * the transition onto it starts at the next grid point (holding: it starts at tao_refproc_resume).
 * q_min/q_max bound the targets [rad] (joint limits); anything else leaves the state untouched. */
tao_refproc_result_t tao_refproc_offer(tao_refproc_state_t *s, const tao_core_chunk_t *chunk, int64_t t_us,
                                       const double q_min[TAO_KIN_NJ], const double q_max[TAO_KIN_NJ]);

/* The reference at core time t_us: q_pos [rad], qd_pos [rad/s] and the desired wrench F_d [N, Nm]. */
void tao_refproc_eval(const tao_refproc_state_t *s, int64_t t_us, double q_pos[TAO_KIN_NJ],
                      double qd_pos[TAO_KIN_NJ], double wrench_d[6]);

/* The underlying (un-gridded) reference in execution at time t [s]: position, velocity, acceleration. */
void tao_refproc_joint_ref_eval(const tao_refproc_joint_ref_t *r, double t, double q[TAO_KIN_NJ],
                                double qd[TAO_KIN_NJ], double qdd[TAO_KIN_NJ]);

/* Quintic minimum-jerk coefficients c[0..5] in tau in [0,1] from (p0, v0, a0) to (p1, v1, a1) over T [s]. */
void tao_quintic_coef(double p0, double v0, double a0, double p1, double v1, double a1, double T, double c[6]);

#ifdef __cplusplus
}
#endif
#endif /* TAO_REFPROC_H */
