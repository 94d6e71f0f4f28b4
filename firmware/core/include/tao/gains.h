/* tao/gains.h — online gain changes: the admittance's M, D, K (admittance.h) and the gate's threshold eta and
 * recovery time blend_time (gate.h), changed on a running core without a bump.
 *
 * A change is an input of the step (tao_core_input_t.gains), like a chunk, so a record log that carries it
 * replays bit for bit. The core validates it with the very bounds of the config loader (tao_core_params_check()
 * on the parameters with the new values in place) and refuses it whole (fault GAINS_REJECTED, counted) if
 * anything is out of range, non-finite, out of order or its ramp is too short or too long.
 * An accepted change is not applied at once: every value moves from the one in force to the new one along
 * the quintic smoothstep over ramp_time,
 *     g(s) = g_from + (10 s^3 - 15 s^4 + 6 s^5) (g_to - g_from),   s = 0 -> 1 in steps of dt / ramp_time,
 * (zero rate of change at both ends), and each cycle of the ramp re-discretizes the admittance for the values
 * of that cycle while its state (e, e') is kept: the offset and its rate stay continuous, only the law that
 * moves them changes, by at most one ramp step per cycle. (ros2_controllers' admittance controller is known to
 * jump its output on parameter updates: it rebuilds its state from the new parameters.) A change arriving
 * during a ramp starts from the values in force at that cycle. The gate's phase s and the residual of a
 * running blend are kept; only its rate dt / blend_time changes. */
#ifndef TAO_GAINS_H
#define TAO_GAINS_H

#include <stdint.h>

#include "tao/admittance.h"
#include "tao/gate.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Ramp time bounds [s]: at least one control period (the core checks >= dt), at most this. */
#define TAO_GAINS_RAMP_MAX_S 60.0

/* The values a change sets (units of admittance.h and gate.h). */
typedef struct {
  double M[6];       /* virtual mass [kg] x3, inertia [kg m^2] x3 */
  double D[6];       /* damping [N s/m] x3, [Nm s/rad] x3 */
  double K[6];       /* anchoring stiffness [N/m] x3, [Nm/rad] x3 */
  double eta;        /* contact threshold on p_c [-] */
  double blend_time; /* recovery (residual removal) time after contact [s] */
} tao_gain_set_t;

/* One change request (tao.gains_t on LCM, TAO_GAINS_<ARM>). */
typedef struct {
  int64_t seq;       /* strictly increasing per arm */
  tao_gain_set_t set;
  double ramp_time;  /* [s], dt <= ramp_time <= TAO_GAINS_RAMP_MAX_S */
} tao_core_gains_t;

/* Why a change was refused (output tel.gains_result; -1 = no change offered this cycle). */
typedef enum {
  TAO_GAINS_ACCEPTED = 0,
  TAO_GAINS_REJECT_BOUNDS = 1, /* a value outside the config's bounds or not finite */
  TAO_GAINS_REJECT_RAMP = 2,   /* ramp_time not finite or outside [dt, TAO_GAINS_RAMP_MAX_S] */
  TAO_GAINS_REJECT_ORDER = 3,  /* seq not above the last accepted one */
  TAO_GAINS_REJECT_TIME = 4,   /* offered on a cycle whose time did not advance (TIME fault): not looked at */
} tao_gains_result_t;

typedef struct {
  tao_gain_set_t from, to, now; /* ramp ends and the values in force this cycle */
  double s;                     /* ramp phase [0, 1] (1 = done) */
  double ds;                    /* per cycle: dt / ramp_time */
  int32_t active;               /* 1 while a ramp runs */
  int64_t last_seq;             /* seq of the last accepted change, -1 before the first */
} tao_gains_state_t;

/* The values in force in a core's params. */
void tao_gains_of(const tao_admittance_params_t *adm, const tao_gate_params_t *gate, tao_gain_set_t *out);

/* No ramp, the given values in force. */
void tao_gains_init(tao_gains_state_t *s, const tao_gain_set_t *now);

/* Start a ramp from the values in force to `to` over ramp_time [s] (validated by the caller), seq accepted. */
void tao_gains_start(tao_gains_state_t *s, const tao_gain_set_t *to, double ramp_time, double dt_s, int64_t seq);

/* One cycle of a running ramp: advances s, updates s->now. Returns 1 if the values changed this cycle. */
int tao_gains_advance(tao_gains_state_t *s);

/* Put `g` (valid values) in force: the admittance re-discretized for its M, D, K with e, e' and the saturation
 * bits kept; the gate's eta and blend_time with g, b_f, s and the residual kept (only ds = dt/blend_time). */
void tao_gains_apply(const tao_gain_set_t *g, tao_admittance_state_t *adm, tao_gate_state_t *gate);

#ifdef __cplusplus
}
#endif
#endif /* TAO_GAINS_H */
