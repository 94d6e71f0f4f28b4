// Seeded random test of the decode + E2E path: 10^6 frames, a third valid, a third a valid frame with one
// mutation (bit flip, length, id, flags, counter), a third random bytes. Nothing may crash (ASan/UBSan run this
// too), every frame is counted exactly once, single-bit flips are never accepted, and whatever is accepted is
// finite and inside the DBC ranges.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

extern "C" {
#include "tao/can_msg.h"
}

namespace {

constexpr uint64_t kSeed = 0x7A0F02CEull;
constexpr int kFrames = 1000000;

struct SplitMix64 {
  uint64_t s;
  uint64_t next() {
    uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * static_cast<double>(next() >> 11) * 0x1.0p-53; }
  unsigned below(unsigned n) { return static_cast<unsigned>(next() % n); }
};

const unsigned kLens[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};

// One valid frame of a random message (values drawn a little beyond the ranges, so clamping is exercised).
void valid_frame(SplitMix64 &r, tao_e2e_tx_t &tx, canfd_frame &f) {
  const tao_can_node_t node = r.below(2) ? TAO_CAN_NODE_FW : TAO_CAN_NODE_ROBOT;
  switch (r.below(9)) {
    case 0: {
      tao_can_sync_t m{static_cast<uint32_t>(r.next()), static_cast<uint8_t>(r.below(2))};
      ASSERT_EQ(tao_can_encode_sync(&tx, &m, &f), TAO_CAN_MSG_OK);
      break;
    }
    case 1: {
      tao_can_joint_cmd_t m{};
      m.mode = static_cast<uint8_t>(r.below(4));
      for (double &q : m.q_cmd_rad) q = r.uniform(-3.5, 3.5);
      ASSERT_GE(tao_can_encode_joint_cmd(&tx, &m, &f), 0);
      break;
    }
    case 2: {
      tao_can_joint_state_t m{};
      for (int j = 0; j < TAO_CAN_NJ; ++j) {
        m.q_rad[j] = r.uniform(-6, 6);
        m.qd_rad_s[j] = r.uniform(-9, 9);
        m.tau_Nm[j] = r.uniform(-90, 90);
        m.status[j] = static_cast<uint8_t>(r.below(4));
      }
      ASSERT_GE(tao_can_encode_joint_state(&tx, &m, &f), 0);
      break;
    }
    case 3: {
      tao_can_wrench_t m{};
      for (int i = 0; i < 3; ++i) {
        m.force_sensor_N[i] = r.uniform(-600, 600);
        m.torque_sensor_Nm[i] = r.uniform(-60, 60);
      }
      ASSERT_GE(tao_can_encode_wrench(&tx, &m, &f), 0);
      break;
    }
    case 4: {
      tao_can_estop_t m{static_cast<uint8_t>(r.below(2)), static_cast<uint8_t>(r.below(6))};
      ASSERT_EQ(tao_can_encode_estop(&tx, node, &m, &f), TAO_CAN_MSG_OK);
      break;
    }
    case 5: {
      tao_can_fault_t m{static_cast<uint16_t>(r.next()), static_cast<uint8_t>(r.below(8)), static_cast<uint32_t>(r.next())};
      ASSERT_EQ(tao_can_encode_fault(&tx, node, &m, &f), TAO_CAN_MSG_OK);
      break;
    }
    case 6: {
      tao_can_gripper_cmd_t m{static_cast<uint8_t>(r.next()), static_cast<uint8_t>(r.below(3)), r.uniform(-0.01, 0.13)};
      ASSERT_GE(tao_can_encode_gripper_cmd(&tx, &m, &f), 0);
      break;
    }
    case 7: {
      tao_can_gripper_state_t m{static_cast<uint8_t>(r.next()), static_cast<uint8_t>(r.next()), r.uniform(-0.01, 0.13),
                                r.uniform(-210, 210)};
      ASSERT_GE(tao_can_encode_gripper_state(&tx, &m, &f), 0);
      break;
    }
    default: {
      tao_can_heartbeat_t m{static_cast<uint8_t>(r.below(5)), static_cast<uint32_t>(r.next())};
      ASSERT_EQ(tao_can_encode_heartbeat(&tx, node, &m, &f), TAO_CAN_MSG_OK);
      break;
    }
  }
}

void expect_sane(const tao_can_msg_t &m) {
  if (m.index == TAO_CAN_IDX_JOINT_STATE) {
    for (int j = 0; j < TAO_CAN_NJ; ++j) {
      ASSERT_TRUE(std::fabs(m.u.joint_state.q_rad[j]) <= 5.2 + 1e-9);
      ASSERT_TRUE(std::fabs(m.u.joint_state.qd_rad_s[j]) <= 8.0 + 1e-9);
      ASSERT_TRUE(std::fabs(m.u.joint_state.tau_Nm[j]) <= 80.0 + 1e-9);
      ASSERT_LE(m.u.joint_state.status[j], 3);
    }
  } else if (m.index == TAO_CAN_IDX_JOINT_CMD) {
    for (double q : m.u.joint_cmd.q_cmd_rad) ASSERT_TRUE(std::fabs(q) <= 3.2 + 1e-9);
    ASSERT_LE(m.u.joint_cmd.mode, 3);
  } else if (m.index == TAO_CAN_IDX_WRENCH) {
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(std::fabs(m.u.wrench.force_sensor_N[i]) <= 500.0 + 1e-9);
      ASSERT_TRUE(std::fabs(m.u.wrench.torque_sensor_Nm[i]) <= 50.0 + 1e-9);
    }
  } else if (m.index == TAO_CAN_IDX_GRIPPER_CMD) {
    ASSERT_TRUE(m.u.gripper_cmd.opening_m >= 0.0 && m.u.gripper_cmd.opening_m <= 0.12 + 1e-9);
    ASSERT_LE(m.u.gripper_cmd.mode, 2);
  } else if (m.index == TAO_CAN_IDX_GRIPPER_STATE) {
    ASSERT_TRUE(m.u.gripper_state.opening_m >= 0.0 && m.u.gripper_state.opening_m <= 0.12 + 1e-9);
    ASSERT_TRUE(std::fabs(m.u.gripper_state.force_N) <= 200.0 + 1e-9);
  }
}

TEST(CanFuzzRandom, AMillionRandomAndMutatedFramesAreClassifiedWithoutCrashOrFalseAcceptance) {
  SplitMix64 r{kSeed};
  tao_e2e_tx_t tx;
  tao_e2e_rx_t rx;
  tao_e2e_tx_init(&tx);
  tao_e2e_rx_init(&rx);
  uint64_t single_flips = 0, accepted = 0;
  for (int i = 0; i < kFrames; ++i) {
    canfd_frame f{};
    bool flipped = false;
    const unsigned kind = r.below(3);
    if (kind == 2) {
      f.can_id = static_cast<canid_t>(r.next());
      f.len = static_cast<uint8_t>(r.below(4) ? kLens[r.below(16)] : r.below(256));
      f.flags = static_cast<uint8_t>(r.next());
      for (auto &b : f.data) b = static_cast<uint8_t>(r.next());
    } else {
      valid_frame(r, tx, f);
      if (kind == 1) {
        switch (r.below(5)) {
          case 0: {
            const unsigned bit = r.below(8u * f.len);
            f.data[bit / 8] = static_cast<uint8_t>(f.data[bit / 8] ^ (1u << (bit % 8)));
            flipped = true;
            break;
          }
          case 1: f.len = static_cast<uint8_t>(kLens[r.below(16)]); break;
          case 2: f.can_id = static_cast<canid_t>(r.below(0x800)); break;
          case 3: f.flags = static_cast<uint8_t>(r.next()); break;
          default: f.data[2] = static_cast<uint8_t>(r.next()); break;  // counter scrambled: CRC breaks too
        }
      }
    }
    tao_can_msg_t m{};
    const tao_e2e_status_t s = tao_can_decode(&rx, &f, &m);
    ASSERT_LT(static_cast<unsigned>(s), static_cast<unsigned>(TAO_E2E_NSTATUS));
    if (flipped) {
      single_flips++;
      ASSERT_EQ(s, TAO_E2E_CORRUPTED) << "frame " << i;
    }
    if (tao_e2e_accepted(s)) {
      accepted++;
      expect_sane(m);
    }
  }
  uint64_t total = 0;
  for (uint64_t c : rx.total.count) total += c;
  EXPECT_EQ(total, static_cast<uint64_t>(kFrames)) << "every frame counted exactly once";
  EXPECT_GT(single_flips, 50000u);
  // About a third of the frames are valid and in sequence per ID at generation; interleaved garbage does
  // not advance the counter state, so most of them must be accepted.
  EXPECT_GT(accepted, static_cast<uint64_t>(kFrames) / 4);
  EXPECT_GT(rx.total.count[TAO_E2E_CORRUPTED], 0u);
  EXPECT_GT(rx.total.count[TAO_E2E_WRONG_LENGTH], 0u);
  EXPECT_GT(rx.total.count[TAO_E2E_UNKNOWN_ID], 0u);
}

}  // namespace
