/* The G1 arm's messages in physical units over the cantools codec; contract in tao/can_msg.h.
 * Per-joint and per-node signals have one name each in the DBC (Q_J1..Q_J7, ESTOP_FW/ESTOP_ROBOT), so the
 * code walks them with X-macros instead of seven copies. */
#include "tao/can_msg.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* The generated codec is compiled here, in this translation unit only (not as its own object), so that its
 * per-signal range and scale functions inline into the message layer: as 63 separate calls per JOINT_STATE
 * they cost more than the work they do. Generated with --use-round; clean under the firmware warnings. */
#include "g1_arm.c"
/* Its pack/unpack a 64-bit word at a time instead of a byte at a time (same bytes, same structs; generated from
 * the DBC by gen_words.py, held to the cantools functions by test_msg.cpp): a JOINT_STATE's 21 signals are 6 word
 * stores instead of 63 byte ORs into memory. */
#include "tao_can_words.h"

#define TAO_JOINTS(X) X(1, 0) X(2, 1) X(3, 2) X(4, 3) X(5, 4) X(6, 5) X(7, 6)
#define TAO_AXES(X) X(x, X, 0) X(y, Y, 1) X(z, Z, 2)

/* Branch hints: the in-range, not-near-a-tie path is the one every 1 kHz frame takes. */
#if defined(__GNUC__)
#define TAO_LIKELY(c) __builtin_expect(!!(c), 1)
#define TAO_UNLIKELY(c) __builtin_expect(!!(c), 0)
#else
#define TAO_LIKELY(c) (c)
#define TAO_UNLIKELY(c) (c)
#endif

/* What encoding found in the input: NaN/Inf (refused) and values clamped to their DBC range (reported). */
typedef struct {
  int bad;
  int clamped;
} enc_flags_t;

/* Clamp v to its DBC range [lo, hi]. NaN/Inf are flagged bad (and replaced by lo so that the rest of the
 * encode stays defined); the caller refuses the message before it touches the frame. */
static inline double clamp_phys(double v, double lo, double hi, enc_flags_t *e) {
  if (TAO_LIKELY(v >= lo && v <= hi)) return v;
  if (!isfinite(v)) {
    e->bad = 1;
    return lo;
  }
  e->clamped = 1;
  return v < lo ? lo : hi;
}

/* An integer next to y (|y| < 2^31): adding 1.5 * 2^52 leaves no fraction bits, so the sum rounds y to an
 * integer in the current rounding mode, and subtracting it back is exact. Needs IEEE double arithmetic as
 * written (no x87 excess precision, no -ffast-math reassociation); otherwise rint(), which is the same
 * thing as a libm call. */
static inline double to_integer(double y) {
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD == 0 && !defined(__FAST_MATH__)
  return (y + 0x1.8p52) - 0x1.8p52;
#else
  return rint(y);
#endif
}

/* Physical -> raw exactly as the generated encoder computes it, round((x - offset) / scale) half away from
 * zero, without its division and libm round call (most of an encode's time otherwise).
 * y = (x - offset) * (1 / scale) is within 3 ulp(y) of that quotient (1/scale, the quotient and the product
 * each round once, <= 2^-53 relative), so within 2^-20 for |y| < 2^31: both have the same nearest integer
 * unless a half-integer lies within 2^-19 of y. Then this returns 0 and the generated encoder decides.
 * to_integer(y) is an integer next to y; |y - it| < 1/2 - 2^-19 makes it the nearest, whatever the rounding mode.
 * x is clamped to [lo, hi], so the |y| bound is a compile-time check on the DBC range.
 * test_msg.cpp holds this to the generated encoder, exact ties and near-ties included. */
static inline int nearest_raw(double x, double lo, double hi, double offset, double inv_scale, int64_t *raw) {
  if (!(fabs((lo - offset) * inv_scale) < 0x1p31 && fabs((hi - offset) * inv_scale) < 0x1p31)) return 0;
  const double y = (x - offset) * inv_scale;
  const double r = to_integer(y);
  if (TAO_UNLIKELY(!(fabs(y - r) < 0.5 - 0x1p-19))) return 0;
  *raw = (int64_t)r;
  return 1;
}

/* raw.<sig> of message <msg> from the physical value v: clamped to the DBC range, then scaled. */
#define PUT(type, msg, MSG, sig, SIG, v)                                                                  \
  do {                                                                                                    \
    const double lo_ = TAO_CAN_##MSG##_##SIG##_MIN_PHYS, hi_ = TAO_CAN_##MSG##_##SIG##_MAX_PHYS;          \
    const double x_ = clamp_phys((v), lo_, hi_, &e);                                                      \
    int64_t r_;                                                                                           \
    raw.sig = nearest_raw(x_, lo_, hi_, TAO_CAN_##MSG##_##SIG##_OFFSET, 1.0 / TAO_CAN_##MSG##_##SIG##_SCALE, \
                          &r_)                                                                            \
                  ? (type)r_                                                                              \
                  : g1_arm_##msg##_##sig##_encode(x_);                                                    \
  } while (0);

/* Frame header, E2E stamp and the result code common to every encoder. pack_rc is the generated pack's.
 * Encoders validate their whole input before they touch the frame: packing and stamping go straight into
 * it (a staging copy would cost a store-forwarding stall per frame). Neither can fail for a message of the
 * DBC packed by its own generated function; if one did, the result is EINVAL and the frame is not to be sent. */
static int finish(tao_e2e_tx_t *tx, uint32_t id, int pack_rc, int clamped, struct canfd_frame *f) {
  if (pack_rc < 0) return TAO_CAN_MSG_EINVAL;
  f->can_id = id;
  f->len = (uint8_t)pack_rc;
  f->flags = CANFD_FDF | CANFD_BRS;
  if (tao_e2e_protect(tx, f) != 0) return TAO_CAN_MSG_EINVAL;
  return clamped ? TAO_CAN_MSG_CLAMPED : TAO_CAN_MSG_OK;
}

int tao_can_encode_sync(tao_e2e_tx_t *tx, const tao_can_sync_t *m, struct canfd_frame *f) {
  if (!tx || !m || !f) return TAO_CAN_MSG_EINVAL;
  struct g1_arm_sync_t raw;
  g1_arm_sync_init(&raw);
  raw.sync_cycle = m->cycle;
  raw.sync_mode = m->mode;
  memset(f, 0, sizeof(*f));
  return finish(tx, G1_ARM_SYNC_FRAME_ID, tao_can_words_pack_sync(f->data, &raw, sizeof(f->data)), 0, f);
}

int tao_can_encode_joint_cmd(tao_e2e_tx_t *tx, const tao_can_joint_cmd_t *m, struct canfd_frame *f) {
  if (!tx || !m || !f || m->mode > TAO_CAN_MODE_SAFE_STOP) return TAO_CAN_MSG_EINVAL;
  struct g1_arm_joint_cmd_t raw;
  g1_arm_joint_cmd_init(&raw);
  enc_flags_t e = {0, 0};
  raw.cmd_cycle = m->cycle;
  raw.cmd_mode = m->mode;
#define X(J, I) PUT(int32_t, joint_cmd, JOINT_CMD, q_cmd_j##J, Q_CMD_J##J, m->q_cmd_rad[I])
  TAO_JOINTS(X)
#undef X
  if (e.bad) return TAO_CAN_MSG_EINVAL;
  memset(f, 0, sizeof(*f));
  return finish(tx, G1_ARM_JOINT_CMD_FRAME_ID, tao_can_words_pack_joint_cmd(f->data, &raw, sizeof(f->data)),
                e.clamped, f);
}

int tao_can_encode_joint_state(tao_e2e_tx_t *tx, const tao_can_joint_state_t *m, struct canfd_frame *f) {
  if (!tx || !m || !f) return TAO_CAN_MSG_EINVAL;
  for (int i = 0; i < TAO_CAN_NJ; ++i) {
    if (m->status[i] > TAO_CAN_JOINT_FAULT) return TAO_CAN_MSG_EINVAL;
  }
  struct g1_arm_joint_state_t raw;
  g1_arm_joint_state_init(&raw);
  enc_flags_t e = {0, 0};
  raw.state_cycle = m->cycle;
#define X(J, I)                                                          \
  raw.status_j##J = m->status[I];                                        \
  PUT(int32_t, joint_state, JOINT_STATE, q_j##J, Q_J##J, m->q_rad[I])     \
  PUT(int16_t, joint_state, JOINT_STATE, qd_j##J, QD_J##J, m->qd_rad_s[I]) \
  PUT(int16_t, joint_state, JOINT_STATE, tau_j##J, TAU_J##J, m->tau_Nm[I])
  TAO_JOINTS(X)
#undef X
  if (e.bad) return TAO_CAN_MSG_EINVAL;
  memset(f, 0, sizeof(*f));
  return finish(tx, G1_ARM_JOINT_STATE_FRAME_ID, tao_can_words_pack_joint_state(f->data, &raw, sizeof(f->data)),
                e.clamped, f);
}

int tao_can_encode_wrench(tao_e2e_tx_t *tx, const tao_can_wrench_t *m, struct canfd_frame *f) {
  if (!tx || !m || !f) return TAO_CAN_MSG_EINVAL;
  struct g1_arm_wrench_t raw;
  g1_arm_wrench_init(&raw);
  enc_flags_t e = {0, 0};
  raw.wrench_cycle = m->cycle;
  raw.ft_status = m->status;
#define X(a, A, I)                                                           \
  PUT(int32_t, wrench, WRENCH, f##a, F##A, m->force_sensor_N[I])              \
  PUT(int32_t, wrench, WRENCH, t##a, T##A, m->torque_sensor_Nm[I])
  TAO_AXES(X)
#undef X
  if (e.bad) return TAO_CAN_MSG_EINVAL;
  memset(f, 0, sizeof(*f));
  return finish(tx, G1_ARM_WRENCH_FRAME_ID, tao_can_words_pack_wrench(f->data, &raw, sizeof(f->data)), e.clamped, f);
}

int tao_can_encode_gripper_cmd(tao_e2e_tx_t *tx, const tao_can_gripper_cmd_t *m, struct canfd_frame *f) {
  if (!tx || !m || !f || m->mode > TAO_CAN_GRIP_HOLD) return TAO_CAN_MSG_EINVAL;
  struct g1_arm_gripper_cmd_t raw;
  g1_arm_gripper_cmd_init(&raw);
  enc_flags_t e = {0, 0};
  raw.grip_cmd_cycle = m->cycle;
  raw.grip_cmd_mode = m->mode;
  PUT(uint16_t, gripper_cmd, GRIPPER_CMD, grip_opening_cmd, GRIP_OPENING_CMD, m->opening_m)
  if (e.bad) return TAO_CAN_MSG_EINVAL;
  memset(f, 0, sizeof(*f));
  return finish(tx, G1_ARM_GRIPPER_CMD_FRAME_ID, tao_can_words_pack_gripper_cmd(f->data, &raw, sizeof(f->data)),
                e.clamped, f);
}

int tao_can_encode_gripper_state(tao_e2e_tx_t *tx, const tao_can_gripper_state_t *m, struct canfd_frame *f) {
  if (!tx || !m || !f) return TAO_CAN_MSG_EINVAL;
  struct g1_arm_gripper_state_t raw;
  g1_arm_gripper_state_init(&raw);
  enc_flags_t e = {0, 0};
  raw.grip_state_cycle = m->cycle;
  raw.grip_status = m->status;
  PUT(uint16_t, gripper_state, GRIPPER_STATE, grip_opening, GRIP_OPENING, m->opening_m)
  PUT(int16_t, gripper_state, GRIPPER_STATE, grip_force, GRIP_FORCE, m->force_N)
  if (e.bad) return TAO_CAN_MSG_EINVAL;
  memset(f, 0, sizeof(*f));
  return finish(tx, G1_ARM_GRIPPER_STATE_FRAME_ID, tao_can_words_pack_gripper_state(f->data, &raw, sizeof(f->data)),
                e.clamped, f);
}

/* Per-node messages: the same layout under one ID per sender (two senders may never share an ID on CAN). */
#define ENCODE_PER_NODE(lc, UC, FILL)                                                              \
  if (from == TAO_CAN_NODE_FW) {                                                                   \
    struct g1_arm_##lc##_fw_t raw;                                                                 \
    g1_arm_##lc##_fw_init(&raw);                                                                   \
    FILL;                                                                                          \
    memset(f, 0, sizeof(*f));                                                                      \
    return finish(tx, G1_ARM_##UC##_FW_FRAME_ID, tao_can_words_pack_##lc##_fw(f->data, &raw, sizeof(f->data)), 0, f); \
  }                                                                                                \
  if (from == TAO_CAN_NODE_ROBOT) {                                                                \
    struct g1_arm_##lc##_robot_t raw;                                                              \
    g1_arm_##lc##_robot_init(&raw);                                                                \
    FILL;                                                                                          \
    memset(f, 0, sizeof(*f));                                                                      \
    return finish(tx, G1_ARM_##UC##_ROBOT_FRAME_ID, tao_can_words_pack_##lc##_robot(f->data, &raw, sizeof(f->data)), 0, f); \
  }                                                                                                \
  return TAO_CAN_MSG_EINVAL;

int tao_can_encode_estop(tao_e2e_tx_t *tx, tao_can_node_t from, const tao_can_estop_t *m, struct canfd_frame *f) {
  if (!tx || !m || !f || m->active > 1u) return TAO_CAN_MSG_EINVAL;
  ENCODE_PER_NODE(estop, ESTOP, (raw.estop_active = m->active, raw.estop_reason = m->reason))
}

int tao_can_encode_fault(tao_e2e_tx_t *tx, tao_can_node_t from, const tao_can_fault_t *m, struct canfd_frame *f) {
  if (!tx || !m || !f) return TAO_CAN_MSG_EINVAL;
  ENCODE_PER_NODE(fault, FAULT, (raw.fault_code = m->code, raw.fault_joint = m->joint, raw.fault_active = m->active))
}

int tao_can_encode_heartbeat(tao_e2e_tx_t *tx, tao_can_node_t from, const tao_can_heartbeat_t *m,
                             struct canfd_frame *f) {
  if (!tx || !m || !f || m->state > TAO_CAN_NODE_FAULT) return TAO_CAN_MSG_EINVAL;
  ENCODE_PER_NODE(heartbeat, HEARTBEAT, (raw.node_state = m->state, raw.uptime_ms = m->uptime_ms))
}
#undef ENCODE_PER_NODE
#undef PUT

/* ---- decoding: unpack, range-check every signal's raw value, then convert -------------------------- */
/* Each decoder writes *m only once every signal passed (so a caller's message is untouched otherwise), and
 * straight into it: decoding into a local and copying it out costs a store-forwarding stall per frame. The
 * caller sets m->index and m->node. */

/* The member of m->u a decoder fills, zeroed first (its padding too: same frame, same bytes). Only the member:
 * a memset of the whole 184-byte message compiles to `rep stos`, ~10 ns of start-up per frame; the union's
 * bytes beyond the member are not part of the result. JOINT_STATE writes every byte of its member (no
 * padding, asserted) and skips this. */
#define CLEARED(m, member) (memset(&(m)->u.member, 0, sizeof((m)->u.member)), &(m)->u.member)
_Static_assert(sizeof(tao_can_joint_state_t) == 8 + 3 * TAO_CAN_NJ * sizeof(double),
               "JOINT_STATE has no padding: its decoder writes every byte");

static int decode_sync(const struct canfd_frame *f, tao_can_msg_t *m) {
  struct g1_arm_sync_t r;
  if (tao_can_words_unpack_sync(&r, f->data, f->len) != 0) return 0;
  tao_can_sync_t *o = CLEARED(m, sync);
  o->cycle = r.sync_cycle;
  o->mode = r.sync_mode;
  return 1;
}

static int decode_joint_cmd(const struct canfd_frame *f, tao_can_msg_t *m) {
  struct g1_arm_joint_cmd_t r;
  if (tao_can_words_unpack_joint_cmd(&r, f->data, f->len) != 0) return 0;
  int ok = g1_arm_joint_cmd_cmd_mode_is_in_range(r.cmd_mode) && r.cmd_mode <= TAO_CAN_MODE_SAFE_STOP;
#define X(J, I) ok &= g1_arm_joint_cmd_q_cmd_j##J##_is_in_range(r.q_cmd_j##J);
  TAO_JOINTS(X)
#undef X
  if (!ok) return 0;
  tao_can_joint_cmd_t *o = CLEARED(m, joint_cmd);
  o->cycle = r.cmd_cycle;
  o->mode = r.cmd_mode;
#define X(J, I) o->q_cmd_rad[I] = g1_arm_joint_cmd_q_cmd_j##J##_decode(r.q_cmd_j##J);
  TAO_JOINTS(X)
#undef X
  return 1;
}

static int decode_joint_state(const struct canfd_frame *f, tao_can_msg_t *m) {
  struct g1_arm_joint_state_t r;
  if (tao_can_words_unpack_joint_state(&r, f->data, f->len) != 0) return 0;
  int ok = 1;
#define X(J, I)                                                    \
  ok &= g1_arm_joint_state_q_j##J##_is_in_range(r.q_j##J);         \
  ok &= g1_arm_joint_state_qd_j##J##_is_in_range(r.qd_j##J);       \
  ok &= g1_arm_joint_state_tau_j##J##_is_in_range(r.tau_j##J);
  TAO_JOINTS(X)
#undef X
  if (!ok) return 0;
  tao_can_joint_state_t *o = &m->u.joint_state; /* every byte written below */
  o->cycle = r.state_cycle;
#define X(J, I)                                                       \
  o->status[I] = r.status_j##J;                                       \
  o->q_rad[I] = g1_arm_joint_state_q_j##J##_decode(r.q_j##J);         \
  o->qd_rad_s[I] = g1_arm_joint_state_qd_j##J##_decode(r.qd_j##J);    \
  o->tau_Nm[I] = g1_arm_joint_state_tau_j##J##_decode(r.tau_j##J);
  TAO_JOINTS(X)
#undef X
  return 1;
}

static int decode_wrench(const struct canfd_frame *f, tao_can_msg_t *m) {
  struct g1_arm_wrench_t r;
  if (tao_can_words_unpack_wrench(&r, f->data, f->len) != 0) return 0;
  int ok = 1;
#define X(a, A, I)                                 \
  ok &= g1_arm_wrench_f##a##_is_in_range(r.f##a);  \
  ok &= g1_arm_wrench_t##a##_is_in_range(r.t##a);
  TAO_AXES(X)
#undef X
  if (!ok) return 0;
  tao_can_wrench_t *o = CLEARED(m, wrench);
  o->cycle = r.wrench_cycle;
  o->status = r.ft_status;
#define X(a, A, I)                                              \
  o->force_sensor_N[I] = g1_arm_wrench_f##a##_decode(r.f##a);   \
  o->torque_sensor_Nm[I] = g1_arm_wrench_t##a##_decode(r.t##a);
  TAO_AXES(X)
#undef X
  return 1;
}

static int decode_gripper_cmd(const struct canfd_frame *f, tao_can_msg_t *m) {
  struct g1_arm_gripper_cmd_t r;
  if (tao_can_words_unpack_gripper_cmd(&r, f->data, f->len) != 0) return 0;
  if (!(r.grip_cmd_mode <= TAO_CAN_GRIP_HOLD && g1_arm_gripper_cmd_grip_opening_cmd_is_in_range(r.grip_opening_cmd)))
    return 0;
  tao_can_gripper_cmd_t *o = CLEARED(m, gripper_cmd);
  o->cycle = r.grip_cmd_cycle;
  o->mode = r.grip_cmd_mode;
  o->opening_m = g1_arm_gripper_cmd_grip_opening_cmd_decode(r.grip_opening_cmd);
  return 1;
}

static int decode_gripper_state(const struct canfd_frame *f, tao_can_msg_t *m) {
  struct g1_arm_gripper_state_t r;
  if (tao_can_words_unpack_gripper_state(&r, f->data, f->len) != 0) return 0;
  if (!(g1_arm_gripper_state_grip_opening_is_in_range(r.grip_opening) &&
        g1_arm_gripper_state_grip_force_is_in_range(r.grip_force)))
    return 0;
  tao_can_gripper_state_t *o = CLEARED(m, gripper_state);
  o->cycle = r.grip_state_cycle;
  o->status = r.grip_status;
  o->opening_m = g1_arm_gripper_state_grip_opening_decode(r.grip_opening);
  o->force_N = g1_arm_gripper_state_grip_force_decode(r.grip_force);
  return 1;
}

/* Per-node messages: the same layout under one ID per sender. OK is the check on the raw struct r. */
#define DECODE_PER_NODE(lc, node_lc, member, OK, FILL)                                                  \
  static int decode_##lc##_##node_lc(const struct canfd_frame *f, tao_can_msg_t *m) {                  \
    struct g1_arm_##lc##_##node_lc##_t r;                                                               \
    if (tao_can_words_unpack_##lc##_##node_lc(&r, f->data, f->len) != 0 || !(OK)) return 0;          \
    tao_can_##lc##_t *o = CLEARED(m, member);                                                        \
    FILL;                                                                                               \
    return 1;                                                                                           \
  }
DECODE_PER_NODE(estop, fw, estop, r.estop_active <= 1u, (o->active = r.estop_active, o->reason = r.estop_reason))
DECODE_PER_NODE(estop, robot, estop, r.estop_active <= 1u, (o->active = r.estop_active, o->reason = r.estop_reason))
DECODE_PER_NODE(fault, fw, fault, 1, (o->code = r.fault_code, o->joint = r.fault_joint, o->active = r.fault_active))
DECODE_PER_NODE(fault, robot, fault, 1,
                (o->code = r.fault_code, o->joint = r.fault_joint, o->active = r.fault_active))
DECODE_PER_NODE(heartbeat, fw, heartbeat, r.node_state <= TAO_CAN_NODE_FAULT,
                (o->state = r.node_state, o->uptime_ms = r.uptime_ms))
DECODE_PER_NODE(heartbeat, robot, heartbeat, r.node_state <= TAO_CAN_NODE_FAULT,
                (o->state = r.node_state, o->uptime_ms = r.uptime_ms))
#undef DECODE_PER_NODE

tao_e2e_status_t tao_can_decode(tao_e2e_rx_t *rx, const struct canfd_frame *f, tao_can_msg_t *out) {
  int idx = -1;
  const tao_e2e_status_t s = tao_e2e_check(rx, f, &idx);
  if (!tao_e2e_accepted(s)) return s;
  tao_can_msg_t scratch;
  tao_can_msg_t *m = out != NULL ? out : &scratch;
  tao_can_node_t node = TAO_CAN_NODE_FW;
  int ok = 0;
  switch (idx) {
    case TAO_CAN_IDX_SYNC: ok = decode_sync(f, m); break;
    case TAO_CAN_IDX_JOINT_CMD: ok = decode_joint_cmd(f, m); break;
    case TAO_CAN_IDX_JOINT_STATE: node = TAO_CAN_NODE_ROBOT; ok = decode_joint_state(f, m); break;
    case TAO_CAN_IDX_WRENCH: node = TAO_CAN_NODE_ROBOT; ok = decode_wrench(f, m); break;
    case TAO_CAN_IDX_GRIPPER_CMD: ok = decode_gripper_cmd(f, m); break;
    case TAO_CAN_IDX_GRIPPER_STATE: node = TAO_CAN_NODE_ROBOT; ok = decode_gripper_state(f, m); break;
    case TAO_CAN_IDX_ESTOP_FW: ok = decode_estop_fw(f, m); break;
    case TAO_CAN_IDX_ESTOP_ROBOT: node = TAO_CAN_NODE_ROBOT; ok = decode_estop_robot(f, m); break;
    case TAO_CAN_IDX_FAULT_FW: ok = decode_fault_fw(f, m); break;
    case TAO_CAN_IDX_FAULT_ROBOT: node = TAO_CAN_NODE_ROBOT; ok = decode_fault_robot(f, m); break;
    case TAO_CAN_IDX_HEARTBEAT_FW: ok = decode_heartbeat_fw(f, m); break;
    case TAO_CAN_IDX_HEARTBEAT_ROBOT: node = TAO_CAN_NODE_ROBOT; ok = decode_heartbeat_robot(f, m); break;
    default: ok = 0; break; /* a DBC message this layer does not know yet: data not usable */
  }
  if (!ok) {
    tao_e2e_reclassify(rx, idx, s, TAO_E2E_OUT_OF_RANGE);
    return TAO_E2E_OUT_OF_RANGE;
  }
  m->index = idx;
  m->node = node;
  return s;
}
