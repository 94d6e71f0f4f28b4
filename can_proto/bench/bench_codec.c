/* Encode + E2E protect + E2E check + decode of one frame, per message kind, in ns per frame; for JOINT_STATE
 * beside its anchor, the cantools-generated C codec alone (no E2E, no range handling), in the same run:
 *   - "physical": the generated per-signal encoders (round(v / scale)), pack, unpack, per-signal decoders:
 *     the same conversion work as ours, minus the CRC, counter, clamping and range checks;
 *   - "raw": pack + unpack of an already scaled struct, the codec's floor.
 * Each sample is the mean over a batch of kBatch frames (the clock costs ~20 ns, more than a SYNC frame).
 * Issue 21's target: ours <= 100 ns p50 for JOINT_STATE (48 B). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_stats.h"
#include "tao/can_msg.h"

enum { kBatch = 100, kSamples = 20000 };
static const double kTargetNs = 100.0;

static volatile double sink;

static void joint_state_input(tao_can_joint_state_t *st) {
  memset(st, 0, sizeof(*st));
  for (int j = 0; j < TAO_CAN_NJ; ++j) {
    st->q_rad[j] = 0.1 * j;
    st->qd_rad_s[j] = -0.2 * j;
    st->tau_Nm[j] = 3.0 * j;
  }
}

static void bench(const char *name, int kind) {
  tao_e2e_tx_t tx;
  tao_e2e_rx_t rx;
  tao_e2e_tx_init(&tx);
  tao_e2e_rx_init(&rx);
  tao_can_joint_cmd_t cmd = {0, TAO_CAN_MODE_POSITION, {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7}};
  tao_can_wrench_t w = {0, TAO_CAN_FT_VALID, {1, 2, 3}, {0.1, 0.2, 0.3}};
  tao_can_sync_t sy = {0, 0};
  double *s = malloc(sizeof(double) * kSamples);
  for (int i = 0; i < kSamples; ++i) {
    const uint64_t t0 = bench_now_ns();
    for (int b = 0; b < kBatch; ++b) {
      struct canfd_frame f;
      tao_can_msg_t m;
      switch (kind) {
        case 1: cmd.q_cmd_rad[0] += 1e-6; tao_can_encode_joint_cmd(&tx, &cmd, &f); break;
        case 2: w.force_sensor_N[2] += 1e-3; tao_can_encode_wrench(&tx, &w, &f); break;
        default: sy.cycle++; tao_can_encode_sync(&tx, &sy, &f); break;
      }
      if (tao_can_decode(&rx, &f, &m) != TAO_E2E_OK) {
        fprintf(stderr, "bench: frame not ok\n");
        exit(1);
      }
      sink = (double)m.index + f.data[3];
    }
    s[i] = (double)(bench_now_ns() - t0) / kBatch;
  }
  char what[96];
  snprintf(what, sizeof(what), "C encode+E2E+decode %s", name);
  bench_report(what, "ns/frame", s, kSamples);
  free(s);
}

/* One batch of the anchor: JOINT_STATE through the generated codec only. physical = 1: with its per-signal
 * scaling. Returns ns per frame. */
static double batch_generated(tao_can_joint_state_t *st, int physical, int i) {
  const uint64_t t0 = bench_now_ns();
  for (int b = 0; b < kBatch; ++b) {
    struct g1_arm_joint_state_t raw, back;
    uint8_t data[64];
    g1_arm_joint_state_init(&raw);
    st->q_rad[0] += 1e-6;
    if (physical) {
#define X(J, I)                                                           \
  raw.q_j##J = g1_arm_joint_state_q_j##J##_encode(st->q_rad[I]);          \
  raw.qd_j##J = g1_arm_joint_state_qd_j##J##_encode(st->qd_rad_s[I]);     \
  raw.tau_j##J = g1_arm_joint_state_tau_j##J##_encode(st->tau_Nm[I]);
      X(1, 0) X(2, 1) X(3, 2) X(4, 3) X(5, 4) X(6, 5) X(7, 6)
#undef X
    } else {
      raw.q_j1 = (int32_t)(i + b);
      raw.qd_j4 = 7;
      raw.tau_j7 = -3;
    }
    g1_arm_joint_state_pack(data, &raw, sizeof(data));
    g1_arm_joint_state_unpack(&back, data, G1_ARM_JOINT_STATE_LENGTH);
    if (physical) {
      tao_can_joint_state_t out;
#define X(J, I)                                                             \
  out.q_rad[I] = g1_arm_joint_state_q_j##J##_decode(back.q_j##J);           \
  out.qd_rad_s[I] = g1_arm_joint_state_qd_j##J##_decode(back.qd_j##J);      \
  out.tau_Nm[I] = g1_arm_joint_state_tau_j##J##_decode(back.tau_j##J);
      X(1, 0) X(2, 1) X(3, 2) X(4, 3) X(5, 4) X(6, 5) X(7, 6)
#undef X
      sink = out.q_rad[0] + out.tau_Nm[6];
    } else {
      sink = back.q_j1;
    }
  }
  return (double)(bench_now_ns() - t0) / kBatch;
}

/* One batch of ours: encode + E2E protect + E2E check + decode of JOINT_STATE. */
static double batch_ours(tao_e2e_tx_t *tx, tao_e2e_rx_t *rx, tao_can_joint_state_t *st) {
  const uint64_t t0 = bench_now_ns();
  for (int b = 0; b < kBatch; ++b) {
    struct canfd_frame f;
    tao_can_msg_t m;
    st->q_rad[0] += 1e-6;
    tao_can_encode_joint_state(tx, st, &f);
    if (tao_can_decode(rx, &f, &m) != TAO_E2E_OK) {
      fprintf(stderr, "bench: frame not ok\n");
      exit(1);
    }
    sink = m.u.joint_state.q_rad[0];
  }
  return (double)(bench_now_ns() - t0) / kBatch;
}

/* JOINT_STATE: ours and both anchors, batch after batch in turn, so that all three see the same machine load. */
static void bench_joint_state(void) {
  tao_e2e_tx_t tx;
  tao_e2e_rx_t rx;
  tao_e2e_tx_init(&tx);
  tao_e2e_rx_init(&rx);
  tao_can_joint_state_t st_ours, st_phys, st_raw;
  joint_state_input(&st_ours);
  joint_state_input(&st_phys);
  joint_state_input(&st_raw);
  double *phys = malloc(sizeof(double) * kSamples), *raw = malloc(sizeof(double) * kSamples),
         *ours = malloc(sizeof(double) * kSamples);
  for (int i = 0; i < kSamples; ++i) {
    phys[i] = batch_generated(&st_phys, 1, i);
    raw[i] = batch_generated(&st_raw, 0, i);
    ours[i] = batch_ours(&tx, &rx, &st_ours);
  }
  const double p_phys = bench_report("anchor: cantools C codec, physical JOINT_STATE", "ns/frame", phys, kSamples);
  const double p_raw = bench_report("anchor: cantools C codec, raw pack+unpack", "ns/frame", raw, kSamples);
  const double p_ours = bench_report("C encode+E2E+decode JOINT_STATE (48 B)", "ns/frame", ours, kSamples);
  printf("JOINT_STATE encode+E2E+decode p50 %.1f ns = %.2fx the cantools codec alone (physical %.1f ns, raw "
         "%.1f ns); target <= %.0f ns p50: %s\n",
         p_ours, p_ours / p_phys, p_phys, p_raw, kTargetNs, p_ours <= kTargetNs ? "MET" : "NOT met");
  free(phys);
  free(raw);
  free(ours);
}

int main(void) {
  bench_joint_state();
  bench("JOINT_CMD (24 B)", 1);
  bench("WRENCH (20 B)", 2);
  bench("SYNC (8 B)", 3);
  return 0;
}
