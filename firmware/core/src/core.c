/* core.c — the parameters' check and one control cycle of one arm (tao/core.h): input checks, the mode machine
 * (safety.c), the law (steps 2-7 of ARCHITECTURE.md: ftcomp, refproc, gate, admittance + IK, limits), the output.
 * Pure: everything lives in tao_core_t. */
#include "tao/core.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tao/kin_math.h"

/* ---------- parameter validation: one message naming the field and the allowed range ---------- */

typedef struct {
  char *msg;
  size_t len;
  int bad;
} check_t;

static void check(check_t *c, const char *name, int idx, double v, double lo, double hi, int lo_open, int hi_open) {
  if (c->bad) return;
  const int ok = isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  if (ok) return;
  c->bad = 1;
  if (!c->msg || c->len == 0) return;
  char field[96];
  if (idx >= 0)
    snprintf(field, sizeof(field), "%s[%d]", name, idx);
  else
    snprintf(field, sizeof(field), "%s", name);
  snprintf(c->msg, c->len, "%s = %.17g: allowed %s%.6g, %.6g%s", field, v, lo_open ? "(" : "[", lo, hi,
           hi_open ? ")" : "]");
}

static void check_vec(check_t *c, const char *name, const double *v, int n, double lo, double hi, int lo_open,
                      int hi_open) {
  for (int i = 0; i < n; ++i) check(c, name, i, v[i], lo, hi, lo_open, hi_open);
}

static const double kBig = 1e6; /* upper bound of "any sane value" for gains and limits */

int tao_core_params_check(const tao_core_params_t *p, char *msg, size_t msg_len) {
  check_t c = {msg, msg_len, 0};
  if (msg && msg_len) msg[0] = '\0';
  check(&c, "dt", -1, p->dt, 1e-4, 1e-2, 0, 0);
  check(&c, "arm", -1, (double)p->arm, 0, TAO_ARM_COUNT - 1, 0, 0);
  check(&c, "tool", -1, (double)p->tool, 0, TAO_TOOL_COUNT - 1, 0, 0);
  check(&c, "ctrl_frame", -1, (double)p->ctrl_frame, 0, TAO_FRAME_COUNT - 1, 0, 0);
  if (c.bad) return -1;
  const double dt = p->dt;
  tao_kin_chain_t chain;
  if (tao_kin_chain_init(&chain, p->arm, p->tool) != TAO_KIN_OK) {
    if (msg && msg_len) snprintf(msg, msg_len, "arm/tool: the kinematics has no chain for arm %d tool %d",
                                 (int)p->arm, (int)p->tool);
    return -1;
  }
  /* ftcomp */
  check_vec(&c, "ftcomp.bias_sensor", p->ftcomp.bias_sensor, 6, -kBig, kBig, 0, 0);
  check(&c, "ftcomp.tool_mass", -1, p->ftcomp.tool_mass, 0.0, 20.0, 0, 0);
  check_vec(&c, "ftcomp.tool_com_sensor", p->ftcomp.tool_com_sensor, 3, -1.0, 1.0, 0, 0);
  check_vec(&c, "ftcomp.gravity_base", p->ftcomp.gravity_base, 3, -20.0, 20.0, 0, 0);
  check(&c, "ftcomp.lpf_cutoff_hz", -1, p->ftcomp.lpf_cutoff_hz, 0.0, 0.4 / dt, 1, 1);
  check(&c, "ftcomp.rezero_samples", -1, (double)p->ftcomp.rezero_samples, 1, 100000, 0, 0);
  /* admittance */
  check_vec(&c, "admittance.M", p->admittance.M, 6, 0.0, kBig, 1, 0);
  check_vec(&c, "admittance.D", p->admittance.D, 6, 0.0, kBig, 1, 0);
  check_vec(&c, "admittance.K", p->admittance.K, 6, 0.0, kBig, 0, 0);
  for (int i = 0; i < 6; ++i) check(&c, "admittance.selection", i, (double)p->admittance.selection[i], 0, 1, 0, 0);
  check_vec(&c, "admittance.vel_max", p->admittance.vel_max, 6, 0.0, 10.0, 1, 0);
  check_vec(&c, "admittance.offset_max", p->admittance.offset_max, 6, 0.0, 3.2, 1, 0);
  check(&c, "admittance.k_track", -1, p->admittance.k_track, 0.0, 0.5 / dt, 0, 0);
  /* gate */
  check(&c, "gate.eta", -1, p->gate.eta, 0.0, 1.0, 1, 0);
  check(&c, "gate.hysteresis", -1, p->gate.hysteresis, 0.0, p->gate.eta, 0, 1);
  check(&c, "gate.blend_time", -1, p->gate.blend_time, dt, 60.0, 0, 0);
  check(&c, "gate.recovery", -1, (double)p->gate.recovery, 0, TAO_GATE_RECOVERY_COUNT - 1, 0, 0);
  /* refproc */
  check(&c, "refproc.ref_rate_hz", -1, p->refproc.ref_rate_hz, 0.05 / dt, 1.0 / dt, 0, 0);
  check(&c, "refproc.poly_degree", -1, (double)p->refproc.poly_degree, 1, TAO_REFPROC_MAX_DEGREE, 0, 0);
  check(&c, "refproc.transition_time", -1, p->refproc.transition_time, dt, 10.0, 0, 0);
  check(&c, "refproc.force_blend_time", -1, p->refproc.force_blend_time, dt, 10.0, 0, 0);
  check(&c, "refproc.transition_peaks", -1, (double)p->refproc.transition_peaks, 0, 1, 0, 0);
  /* safety: inside the URDF */
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    const tao_kin_joint_t *jt = &chain.joint[j];
    check(&c, "safety.q_min", j, p->safety.q_min[j], jt->lower, jt->upper, 0, 1);
    check(&c, "safety.q_max", j, p->safety.q_max[j], p->safety.q_min[j], jt->upper, 1, 0);
    check(&c, "safety.qd_max", j, p->safety.qd_max[j], 0.0, jt->velocity, 1, 0);
    check(&c, "safety.qdd_max", j, p->safety.qdd_max[j], 0.0, 1000.0, 1, 0);
  }
  check(&c, "safety.q_meas_margin", -1, p->safety.q_meas_margin, 0.0, 1.0, 0, 0);
  check(&c, "safety.force_max", -1, p->safety.force_max, 0.0, 2000.0, 1, 0);
  check(&c, "safety.torque_max", -1, p->safety.torque_max, 0.0, 200.0, 1, 0);
  check(&c, "safety.chunk_stale_s", -1, p->safety.chunk_stale_s, dt, 60.0, 0, 0);
  check(&c, "safety.feedback_timeout_s", -1, p->safety.feedback_timeout_s, dt, 10.0, 0, 0);
  /* velocity IK */
  check(&c, "dls.lambda_max", -1, p->dls.lambda_max, 0.0, 10.0, 1, 0);
  check(&c, "dls.sigma_threshold", -1, p->dls.sigma_threshold, 0.0, 10.0, 1, 0);
  check(&c, "dls.k_posture", -1, p->dls.k_posture, 0.0, 0.5 / dt, 0, 0);
  for (int j = 0; j < TAO_KIN_NJ; ++j)
    check(&c, "dls.q_posture", j, p->dls.q_posture[j], chain.joint[j].lower, chain.joint[j].upper, 0, 0);
  check(&c, "dls.k_limit", -1, p->dls.k_limit, 0.0, 0.5 / dt, 0, 0);
  double v_min = chain.joint[0].velocity;
  for (int j = 1; j < TAO_KIN_NJ; ++j) v_min = fmin(v_min, chain.joint[j].velocity);
  check(&c, "dls.qd_max", -1, p->dls.qd_max, 0.0, v_min, 1, 0);
  return c.bad ? -1 : 0;
}

int tao_core_gains_check(const tao_core_t *core, const tao_core_gains_t *g, char *msg, size_t msg_len) {
  if (msg && msg_len) msg[0] = '\0';
  if (g->seq <= core->gains.last_seq) {
    if (msg && msg_len)
      snprintf(msg, msg_len, "seq %lld not above the last accepted %lld", (long long)g->seq,
               (long long)core->gains.last_seq);
    return TAO_GAINS_REJECT_ORDER;
  }
  check_t c = {msg, msg_len, 0};
  check(&c, "ramp_time", -1, g->ramp_time, core->p.dt, TAO_GAINS_RAMP_MAX_S, 0, 0);
  if (c.bad) return TAO_GAINS_REJECT_RAMP;
  /* The parameters with the new values in place, through the config loader's own check: one set of bounds. */
  tao_core_params_t cand = core->p;
  memcpy(cand.admittance.M, g->set.M, sizeof(cand.admittance.M));
  memcpy(cand.admittance.D, g->set.D, sizeof(cand.admittance.D));
  memcpy(cand.admittance.K, g->set.K, sizeof(cand.admittance.K));
  cand.gate.eta = g->set.eta;
  cand.gate.blend_time = g->set.blend_time;
  return tao_core_params_check(&cand, msg, msg_len) == 0 ? TAO_GAINS_ACCEPTED : TAO_GAINS_REJECT_BOUNDS;
}

int tao_core_init(tao_core_t *core, const tao_core_params_t *p, char *msg, size_t msg_len) {
  if (tao_core_params_check(p, msg, msg_len) != 0) return -1;
  memset(core, 0, sizeof(*core));
  core->p = *p;
  if (tao_kin_chain_init(&core->chain, p->arm, p->tool) != TAO_KIN_OK ||
      tao_ftcomp_init(&core->ftcomp, &p->ftcomp, p->dt) != 0 ||
      tao_admittance_init(&core->adm, &p->admittance, p->dt) != 0 || tao_gate_init(&core->gate, &p->gate, p->dt) != 0 ||
      tao_refproc_init(&core->ref, &p->refproc, p->dt) != 0) {
    if (msg && msg_len) snprintf(msg, msg_len, "stage initialisation rejected the parameters");
    return -1;
  }
  tao_refproc_set_limits(&core->ref, p->safety.qd_max, p->safety.qdd_max);
  tao_gain_set_t now;
  tao_gains_of(&p->admittance, &p->gate, &now);
  tao_gains_init(&core->gains, &now);
  tao_gate_set_limits(&core->gate, p->safety.qd_max, p->safety.qdd_max);
  const tao_gripper_params_t gp = {core->chain.gripper.opening_max, core->chain.gripper.rate_max};
  tao_gripper_init(&core->grip, &gp, p->dt);
  core->modes.mode = TAO_MODE_INIT;
  return 0;
}

size_t tao_core_sizeof(void) { return sizeof(tao_core_t); }
size_t tao_core_output_sizeof(void) { return sizeof(tao_core_output_t); }

/* ---------- the cycle ---------- */

static int all_finite(const double *v, int n) {
  for (int i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

static double norm3(const double *v) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

/* |f| or |tau| of a wrench [N, Nm] above the safety limits. */
static int wrench_over_limit(const tao_safety_params_t *sp, const double w[6]) {
  return norm3(w) > sp->force_max || norm3(w + 3) > sp->torque_max;
}

/* An online gain change offered this cycle (validated whole, then ramped in: gains.h), and one cycle of a running
 * ramp, which advances in every mode. Returns the fault bits raised. */
static uint32_t gains_cycle(tao_core_t *core, const tao_core_gains_t *offer, tao_core_output_t *out) {
  uint32_t faults = 0;
  if (offer) {
    out->tel.gains_result = tao_core_gains_check(core, offer, NULL, 0);
    if (out->tel.gains_result == TAO_GAINS_ACCEPTED)
      tao_gains_start(&core->gains, &offer->set, offer->ramp_time, core->p.dt, offer->seq);
    else
      faults |= TAO_FAULT_GAINS_REJECTED;
  }
  if (tao_gains_advance(&core->gains)) {
    const tao_gain_set_t *g = &core->gains.now;
    memcpy(core->p.admittance.M, g->M, sizeof(g->M));
    memcpy(core->p.admittance.D, g->D, sizeof(g->D));
    memcpy(core->p.admittance.K, g->K, sizeof(g->K));
    core->p.gate.eta = g->eta;
    core->p.gate.blend_time = g->blend_time;
    tao_gains_apply(g, &core->adm, &core->gate);
  }
  return faults;
}

static void count_faults(tao_core_t *core, uint32_t faults) {
  for (int i = 0; i < TAO_FAULT_COUNT; ++i)
    if (faults & (1u << i)) core->fault_count[i]++;
}

/* The counters into the output: the first TAO_FAULT_COUNT_CORE where older records have them, the rest appended. */
_Static_assert(TAO_FAULT_COUNT_CORE + TAO_FAULT_COUNT_EXT == TAO_FAULT_COUNT, "every fault bit has a counter");
static void copy_fault_counts(const tao_core_t *core, tao_core_output_t *out) {
  memcpy(out->fault_count, core->fault_count, sizeof(out->fault_count));
  memcpy(out->fault_count_ext, core->fault_count + TAO_FAULT_COUNT_CORE, sizeof(out->fault_count_ext));
}

/* A measured |qd| above this times the URDF velocity limit is JOINT_RANGE: q_cmd never asks for more than qd_max
 * (<= the URDF limit), so a joint that fast is not following the command (a loose or runaway joint, or a bad
 * encoder); the 25 % leave room for the tracking overshoot of a position servo. */
static const double kQdMeasFactor = 1.25;

/* The robot's report (tao_robot_t) -> fault bits (safety.h). DISABLED is no fault: it clears ENABLE. */
static uint32_t robot_faults(uint32_t robot) {
  uint32_t f = 0;
  if (robot & TAO_ROBOT_ESTOP) f |= TAO_FAULT_ROBOT_ESTOP;
  if (robot & (TAO_ROBOT_FAULT | ~TAO_ROBOT_ALL)) f |= TAO_FAULT_ROBOT_FAULT;
  if (robot & TAO_ROBOT_FT_FAULT) f |= TAO_FAULT_FT_SENSOR;
  if (robot & TAO_ROBOT_LINK_LOST) f |= TAO_FAULT_ROBOT_LINK;
  return f;
}

/* Step 1's verdict on the inputs of a cycle. */
typedef struct {
  int time_ok;  /* t_us and the cycle index increase */
  int q_ok;     /* seven finite joint positions: the measured poses exist */
  int input_ok; /* time, joints and wrench are all usable: the law may run on them */
} input_verdict_t;

/* Step 1: time, commands, joints, wrench. Rejected inputs raise their fault bit and never reach q_cmd. */
static uint32_t check_inputs(tao_core_t *core, const tao_core_input_t *in, input_verdict_t *v) {
  const tao_safety_params_t *sp = &core->p.safety;
  uint32_t faults = 0;
  int time_ok = 1;
  if (core->have_cycle) {
    if (in->t_us <= core->last_t_us || in->cycle <= core->last_cycle) {
      faults |= TAO_FAULT_TIME;
      time_ok = 0;
    } else if (in->cycle > core->last_cycle + 1) {
      faults |= TAO_FAULT_CYCLE_SKIPPED;
    }
  }
  if (in->commands & ~(uint32_t)TAO_CMD_ALL) faults |= TAO_FAULT_COMMAND_INVALID;
  int joints_ok = 1;
  v->q_ok = 0;
  if (in->joints.num_joints != TAO_KIN_NJ) {
    faults |= TAO_FAULT_JOINT_SIZE;
    joints_ok = 0;
  } else {
    v->q_ok = all_finite(in->joints.q, TAO_KIN_NJ);
    if (!v->q_ok || !all_finite(in->joints.qd, TAO_KIN_NJ) || !all_finite(in->joints.tau, TAO_KIN_NJ)) {
      faults |= TAO_FAULT_JOINT_NONFINITE;
      joints_ok = 0;
    } else {
      for (int j = 0; j < TAO_KIN_NJ; ++j)
        if (in->joints.q[j] < sp->q_min[j] - sp->q_meas_margin ||
            in->joints.q[j] > sp->q_max[j] + sp->q_meas_margin ||
            fabs(in->joints.qd[j]) > kQdMeasFactor * core->chain.joint[j].velocity) {
          faults |= TAO_FAULT_JOINT_RANGE;
          joints_ok = 0;
        }
    }
  }
  const int wrench_ok = all_finite(in->wrench_raw, 6);
  if (!wrench_ok) faults |= TAO_FAULT_WRENCH_NONFINITE;
  faults |= robot_faults(in->robot);
  if (time_ok) {
    core->have_cycle = 1;
    core->last_cycle = in->cycle;
    core->last_t_us = in->t_us;
  }
  v->time_ok = time_ok;
  v->input_ok = time_ok && joints_ok && wrench_ok;
  return faults;
}

/* The controller point at the current command, FK(q_cmd), computed once per command: for the output's x_cmd at
 * the end of a cycle, then as FK(q_cmd_prev) by the next cycle's contact branch. NULL when the kinematics refuses
 * q_cmd. */
static const tao_pose_t *command_pose(tao_core_t *core) {
  if (!core->T_cmd_valid)
    core->T_cmd_valid = tao_kin_fk(&core->chain, core->q_cmd, core->p.ctrl_frame, &core->T_cmd) == TAO_KIN_OK;
  return core->T_cmd_valid ? &core->T_cmd : NULL;
}

/* INIT -> HOLD: the first valid sample becomes the command, the hold, and the reference's time origin. */
static void start_at_measured_pose(tao_core_t *core, const tao_core_input_t *in) {
  memcpy(core->q_cmd, in->joints.q, sizeof(core->q_cmd));
  core->T_cmd_valid = 0;
  memset(core->qd_cmd, 0, sizeof(core->qd_cmd));
  tao_refproc_set_epoch(&core->ref, in->t_us);
  tao_refproc_hold(&core->ref, core->q_cmd);
  core->last_feedback_t_us = in->t_us;
}

/* Step 7's bus-silence watchdog, on the inputs: FEEDBACK_LOST after feedback_timeout_s without fresh, valid
 * feedback. */
static uint32_t feedback_watchdog(tao_core_t *core, const tao_core_input_t *in, const input_verdict_t *v) {
  if (!v->time_ok) return 0;
  if (in->feedback_fresh && v->input_ok) {
    core->last_feedback_t_us = in->t_us;
    return 0;
  }
  return (double)(in->t_us - core->last_feedback_t_us) * 1e-6 > core->p.safety.feedback_timeout_s
             ? TAO_FAULT_FEEDBACK_LOST
             : 0;
}

/* The poses at the measured q, from one FK (the sensor's): the sensor, the tool centre point (the observation's
 * tool pose, written to T_tool) and the controller point (one of the two, or FK of its own frame). TAO_KIN_OK or
 * the kinematics' error. */
typedef struct {
  tao_pose_t sensor;
  tao_pose_t own;        /* the controller point when it is neither the sensor nor the tool */
  const tao_pose_t *ctrl;
} measured_poses_t;

static int measure_poses(const tao_core_t *core, const double q[TAO_KIN_NJ], tao_pose_t *T_tool,
                         measured_poses_t *T) {
  const tao_frame_t f = core->p.ctrl_frame;
  int kin = tao_kin_fk(&core->chain, q, TAO_FRAME_SENSOR, &T->sensor);
  if (kin != TAO_KIN_OK) return kin;
  tao_pose_mul(&T->sensor, &core->chain.T_sensor_tool, T_tool);
  T->ctrl = f == TAO_FRAME_TOOL ? T_tool : f == TAO_FRAME_SENSOR ? &T->sensor : &T->own;
  if (f != TAO_FRAME_TOOL && f != TAO_FRAME_SENSOR) kin = tao_kin_fk(&core->chain, q, f, &T->own);
  return kin;
}

/* Step 2: F/T compensation at the measured pose, and the compensated wrench against the wrench limit. */
static uint32_t compensate_wrench(tao_core_t *core, const tao_core_input_t *in, const measured_poses_t *T) {
  tao_ftcomp_step(&core->ftcomp, in->wrench_raw, &T->sensor, T->ctrl->p, core->wrench_ext);
  return wrench_over_limit(&core->p.safety, core->wrench_ext) ? TAO_FAULT_WRENCH_LIMIT : 0;
}

/* Step 3's input: a chunk offered to the reference processing. Refused: a desired wrench above the wrench limit
 * (here), a form tao_core_chunk_check() rejects, targets outside the joint limits, order, lateness (refproc_offer,
 * which checks the form: a non-finite wrench is no limit violation here and is refused there). Returns the fault
 * bit of a refused chunk. */
static uint32_t offer_chunk(tao_core_t *core, const tao_core_chunk_t *c, int64_t t_us, tao_core_output_t *out) {
  int res = TAO_REFPROC_ACCEPTED;
  const int frames_ok = c->num_frames >= 1 && c->num_frames <= TAO_CHUNK_MAX_FRAMES;
  for (int k = 0; frames_ok && res == TAO_REFPROC_ACCEPTED && k < c->num_frames; ++k)
    if (wrench_over_limit(&core->p.safety, c->wrench_d[k])) res = TAO_REFPROC_REJECT_INVALID;
  if (res == TAO_REFPROC_ACCEPTED && frames_ok && tao_gripper_check(&core->grip, c) != 0)
    res = TAO_REFPROC_REJECT_INVALID; /* a gripper opening beyond this arm's gripper */
  if (res == TAO_REFPROC_ACCEPTED) {
    double lo[TAO_KIN_NJ], hi[TAO_KIN_NJ];
    for (int j = 0; j < TAO_KIN_NJ; ++j) {
      lo[j] = core->chain.joint[j].lower;
      hi[j] = core->chain.joint[j].upper;
    }
    res = (int)tao_refproc_offer(&core->ref, c, t_us, lo, hi);
  }
  out->tel.chunk_result = res;
  switch (res) {
    case TAO_REFPROC_ACCEPTED:
      core->have_chunk = 1;
      core->last_chunk_t_us = t_us;
      core->p_contact = c->p_contact;
      tao_gripper_offer(&core->grip, c);
      return 0;
    case TAO_REFPROC_REJECT_INVALID: return TAO_FAULT_CHUNK_INVALID;
    case TAO_REFPROC_REJECT_ORDER: return TAO_FAULT_CHUNK_ORDER;
    default: return TAO_FAULT_CHUNK_LATE;
  }
}

/* A re-zero of the F/T bias (step 2's calibration) only out of contact. */
static uint32_t request_rezero(tao_core_t *core) {
  if (core->gate.g || core->gate.blending || core->p_contact >= core->p.gate.eta) return TAO_FAULT_REZERO_REJECTED;
  tao_ftcomp_request_rezero(&core->ftcomp);
  return 0;
}

/* The mode machine (safety.c) on this cycle's evidence; HOLD -> RUN starts the reference from where the arm
 * stands, with a minimum-jerk transition onto the chunk. Returns the fault bits the machine raises. */
static uint32_t update_mode(tao_core_t *core, const tao_core_input_t *in, uint32_t faults, int chunk_fresh) {
  const int enable = (in->commands & TAO_CMD_ENABLE) && !(in->robot & TAO_ROBOT_DISABLED);
  const tao_mode_event_t ev = {.faults = faults, .enable = enable,
                               .clear_fault = (in->commands & TAO_CMD_CLEAR_FAULT) != 0, .chunk_fresh = chunk_fresh,
                               .can_resume = core->ref.ref.poly_valid, .qd_cmd = core->qd_cmd};
  const int32_t before = core->modes.mode;
  const uint32_t raised = tao_mode_update(&core->modes, &ev);
  if (core->modes.mode == TAO_MODE_RUN && before != TAO_MODE_RUN) {
    tao_refproc_hold(&core->ref, core->q_cmd);
    (void)tao_refproc_resume(&core->ref, in->t_us); /* cannot fail: ev.can_resume */
  }
  return raised;
}

/* Step 5, the contact branch of Algorithm 1: admittance -> target pose -> DLS IK at q_cmd_prev -> q_des. 0 or
 * -1 (kinematics failed). */
static int contact_branch(tao_core_t *core, const double q_pos[TAO_KIN_NJ], const double qd_pos[TAO_KIN_NJ],
                          const double wrench_d[6], double q_des[TAO_KIN_NJ], tao_core_output_t *out) {
  const tao_frame_t f = core->p.ctrl_frame;
  tao_pose_t T_d;
  double J_d[6 * TAO_KIN_NJ], twist_d[6], twist[6], qd[TAO_KIN_NJ];
  if (tao_kin_jacobian(&core->chain, q_pos, f, J_d, &T_d) == TAO_KIN_EINVAL) return -1;
  const tao_pose_t *T_cmd = command_pose(core); /* FK(q_cmd_prev) */
  if (!T_cmd) return -1;
  if (!core->gate.g_prev) { /* contact entry: start from where the command is, at rest relative to x_d */
    double e0[6];
    const double zero[6] = {0};
    tao_pose_error(T_cmd, &T_d, e0);
    tao_admittance_reset(&core->adm, e0, zero);
  }
  tao_admittance_step(&core->adm, core->wrench_ext, wrench_d);
  for (int r = 0; r < 6; ++r) { /* xd_d = J(q_pos) qd_pos */
    double v = 0.0;
    for (int j = 0; j < TAO_KIN_NJ; ++j) v += J_d[r * TAO_KIN_NJ + j] * qd_pos[j];
    twist_d[r] = v;
  }
  tao_admittance_twist(&core->adm, &T_d, twist_d, T_cmd, twist);
  tao_kin_dls_info_t info;
  memset(&info, 0, sizeof(info));
  if (tao_kin_dls_velocity(&core->chain, core->q_cmd, f, twist, &core->p.dls, qd, &info) == TAO_KIN_EINVAL)
    return -1;
  if (!all_finite(qd, TAO_KIN_NJ)) return -1;
  for (int j = 0; j < TAO_KIN_NJ; ++j) q_des[j] = core->q_cmd[j] + core->p.dt * qd[j];
  out->tel.ik_sigma_min = info.sigma_min;
  out->tel.ik_lambda = info.lambda;
  return 0;
}

/* The law in RUN on valid inputs: step 4 gate -> step 5 contact branch or step 6 position branch -> step 7
 * limiter. A kinematics failure is fatal: nothing of it reaches q_cmd, the arm decelerates. Returns the limiter
 * bits; q_new is the next command. */
static uint32_t run_law(tao_core_t *core, const double q_pos[TAO_KIN_NJ], const double qd_pos[TAO_KIN_NJ],
                        const double wrench_d[6], double q_new[TAO_KIN_NJ], uint32_t *faults,
                        tao_core_output_t *out) {
  const tao_core_params_t *p = &core->p;
  double q_des[TAO_KIN_NJ];
  int ok = 1;
  if (tao_gate_update(&core->gate, core->p_contact)) {
    ok = contact_branch(core, q_pos, qd_pos, wrench_d, q_des, out) == 0;
    tao_gate_contact(&core->gate);
  } else {
    tao_gate_position(&core->gate, core->q_cmd, q_pos, q_des);
  }
  tao_gate_end_cycle(&core->gate);
  if (ok && all_finite(q_des, TAO_KIN_NJ))
    return tao_safety_limit(&p->safety, p->dt, core->q_cmd, core->qd_cmd, q_des, q_new);
  *faults |= TAO_FAULT_KINEMATICS;
  tao_mode_fault(&core->modes, TAO_FAULT_KINEMATICS);
  tao_safety_decelerate(&p->safety, p->dt, core->q_cmd, core->qd_cmd, q_new);
  return 0;
}

/* HOLD and FAULT (or RUN on a rejected input), step 7: decelerate and hold the last command; out of RUN the
 * reference becomes that hold and the gate starts afresh. */
static void decelerate_and_hold(tao_core_t *core, double q_new[TAO_KIN_NJ]) {
  tao_safety_decelerate(&core->p.safety, core->p.dt, core->q_cmd, core->qd_cmd, q_new);
  if (core->modes.mode != TAO_MODE_RUN) {
    tao_refproc_hold(&core->ref, q_new);
    tao_gate_reset(&core->gate);
  }
}

/* FAULT with a robot stop latched: the robot holds the arm, the command follows where it is (clamped to the
 * command limits, at rest); the reference becomes that hold. Only with valid joints: else the last command holds.
 * Returns 1 when q_new follows the measured q. */
static int follow_measured(tao_core_t *core, const tao_core_input_t *in, int joints_ok, double q_new[TAO_KIN_NJ]) {
  const tao_safety_params_t *sp = &core->p.safety;
  if (core->modes.mode != TAO_MODE_FAULT || !(core->modes.faults_latched & TAO_FAULTS_ROBOT_STOPPED)) return 0;
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    const double q = joints_ok ? in->joints.q[j] : core->q_cmd[j];
    q_new[j] = q < sp->q_min[j] ? sp->q_min[j] : (q > sp->q_max[j] ? sp->q_max[j] : q);
  }
  tao_refproc_hold(&core->ref, q_new);
  tao_gate_reset(&core->gate);
  return 1;
}

/* The output of a cycle past INIT: the command and its state, then the telemetry of the stages. */
static void assemble_output(tao_core_t *core, uint32_t faults, uint32_t limits, const double q_pos[TAO_KIN_NJ],
                            const double qd_pos[TAO_KIN_NJ], const double wrench_d[6], double chunk_age_s,
                            uint32_t robot, int32_t robot_stopped, tao_core_output_t *out) {
  memcpy(out->q_cmd, core->q_cmd, sizeof(out->q_cmd));
  memcpy(out->qd_cmd, core->qd_cmd, sizeof(out->qd_cmd));
  out->mode = core->modes.mode;
  out->faults = faults;
  out->faults_latched = core->modes.faults_latched;
  out->limits = limits;
  memcpy(out->wrench_ext, core->wrench_ext, sizeof(out->wrench_ext));
  out->gate = core->gate.g;
  out->blending = core->gate.blending;
  out->blend_s = core->gate.s;
  copy_fault_counts(core, out);
  out->robot = robot;
  out->robot_stopped = robot_stopped;
  tao_core_telemetry_t *tel = &out->tel;
  memcpy(tel->q_pos, q_pos, sizeof(tel->q_pos));
  memcpy(tel->qd_pos, qd_pos, sizeof(tel->qd_pos));
  memcpy(tel->wrench_d, wrench_d, sizeof(tel->wrench_d));
  memcpy(tel->adm_e, core->adm.e, sizeof(tel->adm_e));
  memcpy(tel->adm_e_dot, core->adm.e_dot, sizeof(tel->adm_e_dot));
  const tao_pose_t *T_cmd = command_pose(core);
  if (T_cmd) {
    memcpy(tel->x_cmd, T_cmd->p, sizeof(T_cmd->p));
    tao_so3_log(T_cmd->R, tel->x_cmd + 3);
  }
  tel->p_contact = core->p_contact;
  tel->chunk_age_s = chunk_age_s;
  tel->chunk_seq = core->have_chunk ? core->ref.last_seq : -1;
  tel->frames_skipped = core->ref.frames_skipped;
  tel->adm_saturated = core->adm.saturated;
  tel->rezero_count = core->ftcomp.rezero_done;
  tel->rezero_active = core->ftcomp.rezero_active;
  out->gripper_cmd = core->grip.cmd;
  out->gripper_ref = core->grip.ref;
  out->gripper_limited = core->grip.limited;
}

int tao_core_step(tao_core_t *core, const tao_core_input_t *in, tao_core_output_t *out) {
  memset(out, 0, sizeof(*out));
  out->cycle = in->cycle;
  out->t_us = in->t_us;
  out->tel.chunk_result = -1;
  out->tel.gains_result = -1;

  /* Step 1: the inputs at the door; the measured poses (step 2's, and the observation's tool pose) */
  input_verdict_t v;
  uint32_t faults = check_inputs(core, in, &v);
  /* An online gain change, and the ramp of one (before INIT's exit: a change is never dropped unanswered) */
  if (v.time_ok) {
    faults |= gains_cycle(core, in->gains, out);
  } else if (in->gains) { /* answered all the same: the sender waits for a verdict */
    out->tel.gains_result = TAO_GAINS_REJECT_TIME;
    faults |= TAO_FAULT_GAINS_REJECTED;
  }
  out->tel.gains_seq = core->gains.last_seq;
  out->tel.gains_ramp_s = core->gains.s;
  measured_poses_t T;
  const int kin = v.q_ok ? measure_poses(core, in->joints.q, &out->tel.T_tool, &T) : TAO_KIN_EINVAL;

  /* INIT: nothing is commanded before the first valid sample */
  if (core->modes.mode == TAO_MODE_INIT) {
    /* ... and not while the robot reports a stop or a fault: INIT sends DISABLED, which is how it resets */
    if (!tao_mode_leave_init(&core->modes, v.input_ok && in->feedback_fresh && !(faults & TAO_FAULTS_FATAL))) {
      count_faults(core, faults);
      out->faults = faults;
      out->mode = TAO_MODE_INIT;
      out->robot = in->robot;
      copy_fault_counts(core, out);
      return out->mode;
    }
    start_at_measured_pose(core, in);
  }
  faults |= feedback_watchdog(core, in, &v);

  /* Step 2: F/T compensation at the measured pose */
  if (v.input_ok) faults |= kin == TAO_KIN_OK ? compensate_wrench(core, in, &T) : TAO_FAULT_KINEMATICS;

  /* Step 3's input: the chunk that arrived; then the re-zero command (out of contact only) */
  if (in->chunk && v.time_ok) faults |= offer_chunk(core, in->chunk, in->t_us, out);
  const double chunk_age = core->have_chunk ? (double)(in->t_us - core->last_chunk_t_us) * 1e-6 : -1.0;
  const int chunk_fresh = core->have_chunk && chunk_age < core->p.safety.chunk_stale_s;
  if (in->commands & TAO_CMD_REZERO) faults |= request_rezero(core);

  /* The mode machine: RUN runs the law, HOLD and FAULT hold */
  faults |= update_mode(core, in, faults, chunk_fresh);

  /* Step 3: the reference at t; RUN: steps 4-7 (gate, contact or position branch, limiter); else hold */
  double q_pos[TAO_KIN_NJ], qd_pos[TAO_KIN_NJ], wrench_d[6], q_new[TAO_KIN_NJ];
  tao_refproc_eval(&core->ref, in->t_us, q_pos, qd_pos, wrench_d);
  uint32_t limits = 0;
  int32_t stopped = 0;
  if (core->modes.mode == TAO_MODE_RUN && v.input_ok)
    limits = run_law(core, q_pos, qd_pos, wrench_d, q_new, &faults, out);
  else if (!(stopped = follow_measured(core, in, v.q_ok, q_new)))
    decelerate_and_hold(core, q_new);
  /* A cycle the robot cannot take (no new SYNC: its command carries a stale cycle) holds the command the robot
   * applies, so that the next one it takes is one limiter step from it (safety.h, TAO_ROBOT_SYNC_GAP). */
  const int robot_holds = (in->robot & TAO_ROBOT_SYNC_GAP) && !stopped;
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    if (robot_holds) q_new[j] = core->q_cmd[j];
    core->qd_cmd[j] = (stopped || robot_holds) ? 0.0 : (q_new[j] - core->q_cmd[j]) / core->p.dt; /* at rest */
    core->q_cmd[j] = q_new[j];
  }
  core->T_cmd_valid = 0;
  if (core->modes.mode == TAO_MODE_RUN) tao_gate_track(&core->gate, core->q_cmd, q_pos); /* the recovery's start */

  /* The gripper's column beside the joints: it follows while the law runs, else it holds (gripper.h) */
  if (in->gripper_fresh) tao_gripper_start(&core->grip, in->gripper_opening);
  const tao_gripper_mode_t grip = tao_gripper_step(&core->grip, in->t_us, core->modes.mode == TAO_MODE_RUN && v.input_ok);

  /* The output */
  count_faults(core, faults);
  assemble_output(core, faults, limits, q_pos, qd_pos, wrench_d, chunk_age, in->robot, stopped, out);
  out->gripper_mode = grip;
  return out->mode;
}
