/* safety.c — step 7: the mode machine, the q_cmd limiter, decelerate-and-hold, fault and mode names
 * (see tao/safety.h). The input checks and the watchdogs' clocks live in core.c, where the inputs meet. */
#include "tao/safety.h"

#include <math.h>

static const char *const kFaultNames[TAO_FAULT_COUNT] = {
    "JOINT_NONFINITE", "JOINT_SIZE",   "JOINT_RANGE",  "WRENCH_NONFINITE", "WRENCH_LIMIT",
    "TIME",            "FEEDBACK_LOST", "KINEMATICS",  "CHUNK_INVALID",    "CHUNK_ORDER",
    "CHUNK_LATE",      "CHUNK_STALE",  "REZERO_REJECTED", "CYCLE_SKIPPED", "COMMAND_INVALID",
    "ROBOT_ESTOP",     "ROBOT_FAULT",  "FT_SENSOR",    "ROBOT_LINK",
    "GAINS_REJECTED",
};

const char *tao_fault_name(uint32_t bit) {
  for (uint32_t i = 0; i < TAO_FAULT_COUNT; ++i)
    if (bit == (1u << i)) return kFaultNames[i];
  return "?";
}

char *tao_fault_string(uint32_t faults, char *buf, uint32_t len) {
  if (len == 0) return buf;
  uint32_t n = 0;
  buf[0] = '\0';
  for (uint32_t i = 0; i < 32; ++i) {
    if (!(faults & (1u << i))) continue;
    const char *name = i < TAO_FAULT_COUNT ? kFaultNames[i] : "?";
    if (n > 0 && n + 1 < len) buf[n++] = '|';
    for (const char *c = name; *c && n + 1 < len; ++c) buf[n++] = *c;
    buf[n] = '\0';
  }
  return buf;
}

const char *tao_mode_name(int32_t mode) {
  switch (mode) {
    case TAO_MODE_INIT: return "INIT";
    case TAO_MODE_HOLD: return "HOLD";
    case TAO_MODE_RUN: return "RUN";
    case TAO_MODE_FAULT: return "FAULT";
    default: return "?";
  }
}

int tao_mode_leave_init(tao_safety_mode_t *m, int valid_sample) {
  if (!valid_sample) return 0;
  m->mode = TAO_MODE_HOLD;
  return 1;
}

static int at_rest(const double qd[TAO_KIN_NJ]) {
  int rest = 1;
  for (int j = 0; j < TAO_KIN_NJ; ++j) rest &= qd[j] == 0.0;
  return rest;
}

uint32_t tao_mode_update(tao_safety_mode_t *m, const tao_mode_event_t *ev) {
  /* At most one transition per cycle, so a cycle that clears a fault ends in HOLD whatever else it brings. */
  uint32_t raised = 0;
  const uint32_t fatal = ev->faults & (uint32_t)TAO_FAULTS_FATAL;
  if (!ev->enable) m->await_enable_edge = 0; /* ENABLE released: the next ENABLE is a new request */
  if (fatal) {
    m->faults_latched |= fatal;
    m->mode = TAO_MODE_FAULT;
  } else if (m->mode == TAO_MODE_FAULT) {
    if (ev->clear_fault) {
      m->faults_latched = 0;
      m->mode = TAO_MODE_HOLD;
      m->await_enable_edge = ev->enable; /* a reset never restarts motion: ENABLE held through it must be re-given */
    }
  } else if (m->mode == TAO_MODE_RUN) {
    if (!ev->enable || !ev->chunk_fresh) {
      if (!ev->chunk_fresh) raised |= TAO_FAULT_CHUNK_STALE;
      m->mode = TAO_MODE_HOLD;
    }
  } else if (m->mode == TAO_MODE_HOLD) {
    if (ev->enable && !m->await_enable_edge && ev->chunk_fresh && ev->can_resume && at_rest(ev->qd_cmd))
      m->mode = TAO_MODE_RUN;
  }
  return raised;
}

void tao_mode_fault(tao_safety_mode_t *m, uint32_t fatal) {
  m->faults_latched |= fatal;
  m->mode = TAO_MODE_FAULT;
}

static double clampd(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

uint32_t tao_safety_limit(const tao_safety_params_t *p, double dt_s, const double q_cmd_prev[TAO_KIN_NJ],
                          const double qd_cmd_prev[TAO_KIN_NJ], const double q_des[TAO_KIN_NJ],
                          double q_cmd[TAO_KIN_NJ]) {
  uint32_t bits = 0;
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    const double step_prev = qd_cmd_prev[j] * dt_s;
    double step = q_des[j] - q_cmd_prev[j];
    if (!isfinite(step)) step = step_prev; /* never let a non-finite request through (the core faults first) */
    /* acceleration: the step may change by qdd_max dt^2 per cycle */
    const double da = p->qdd_max[j] * dt_s * dt_s;
    const double step_a = clampd(step, step_prev - da, step_prev + da);
    if (step_a != step) bits |= TAO_LIMIT_ACCELERATION;
    /* velocity */
    const double dv = p->qd_max[j] * dt_s;
    const double step_v = clampd(step_a, -dv, dv);
    if (step_v != step_a) bits |= TAO_LIMIT_VELOCITY;
    /* position wins at the boundary */
    const double q = q_cmd_prev[j] + step_v;
    q_cmd[j] = clampd(q, p->q_min[j], p->q_max[j]);
    if (q_cmd[j] != q) bits |= TAO_LIMIT_POSITION;
  }
  return bits;
}

void tao_safety_decelerate(const tao_safety_params_t *p, double dt_s, const double q_cmd_prev[TAO_KIN_NJ],
                           const double qd_cmd_prev[TAO_KIN_NJ], double q_cmd[TAO_KIN_NJ]) {
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    /* brake at qdd_max: |v| shrinks by qdd_max dt per cycle down to exactly 0 (then q_cmd holds) */
    const double v = qd_cmd_prev[j];
    const double mag = fmax(fabs(v) - p->qdd_max[j] * dt_s, 0.0);
    const double v_new = copysign(fmin(mag, p->qd_max[j]), v);
    q_cmd[j] = clampd(q_cmd_prev[j] + v_new * dt_s, p->q_min[j], p->q_max[j]);
  }
}
