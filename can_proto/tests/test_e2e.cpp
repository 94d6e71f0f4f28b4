// E2E layer: CRC check value, and the receiver classification of corrupted, repeated, skipped, reordered,
// wrong-length and unknown frames, each counted in the per-message and total counters.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

extern "C" {
#include "tao/can_msg.h"
}

namespace {

TEST(CanE2e, CrcIsCcittFalseOverTheIdThenThePayloadAfterTheCrcField) {
  // CRC-16/CCITT-FALSE check value: crc("123456789") = 0x29B1 (Greg Cook's CRC catalogue).
  // The ID bytes come first: id 0x3231 contributes "1","2"; payload bytes 2.. carry "3456789".
  uint8_t data[9] = {0xEE, 0xEE, '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(tao_e2e_crc(0x3231u, data, 9), 0x29B1u);
}

// The slicing-by-16 CRC against the textbook bit-at-a-time CRC-16/CCITT-FALSE over [id lo, id hi, data[2..len)],
// for every length 0..64 (every slicing path: 16-, 8-, 4-byte steps and single bytes), random IDs and payloads.
uint16_t crc_bitwise(uint32_t can_id, const uint8_t *data, unsigned len) {
  std::vector<uint8_t> msg{static_cast<uint8_t>(can_id & 0xFF), static_cast<uint8_t>((can_id >> 8) & 0xFF)};
  for (unsigned i = 2; i < len; ++i) msg.push_back(data[i]);
  uint16_t crc = 0xFFFF;
  for (uint8_t b : msg) {
    crc = static_cast<uint16_t>(crc ^ (b << 8));
    for (int k = 0; k < 8; ++k) crc = static_cast<uint16_t>((crc & 0x8000) ? (crc << 1) ^ 0x1021 : crc << 1);
  }
  return crc;
}

TEST(CanE2e, CrcEqualsTheBitAtATimeDefinitionForEveryLength) {
  uint32_t s = 12345;
  auto next = [&] { return s = s * 1664525u + 1013904223u; };
  for (int trial = 0; trial < 200; ++trial) {
    uint8_t data[64];
    for (uint8_t &b : data) b = static_cast<uint8_t>(next() >> 24);
    const uint32_t id = next() & CAN_SFF_MASK;
    for (unsigned len = 0; len <= 64; ++len)
      ASSERT_EQ(tao_e2e_crc(id, data, len), crc_bitwise(id, data, len)) << "id " << id << " len " << len;
  }
}

// A stream of SYNC frames from one sender, counter 0, 1, 2, ...
std::vector<canfd_frame> sync_stream(int n) {
  tao_e2e_tx_t tx;
  tao_e2e_tx_init(&tx);
  std::vector<canfd_frame> out(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    tao_can_sync_t s{static_cast<uint32_t>(i), 0};
    EXPECT_EQ(tao_can_encode_sync(&tx, &s, &out[static_cast<size_t>(i)]), TAO_CAN_MSG_OK);
  }
  return out;
}

class E2eRx : public ::testing::Test {
 protected:
  void SetUp() override { tao_e2e_rx_init(&rx_); }
  tao_e2e_status_t check(const canfd_frame &f) { return tao_e2e_check(&rx_, &f, nullptr); }
  uint64_t n(tao_e2e_status_t s) const { return rx_.per_msg[TAO_CAN_IDX_SYNC].count[s]; }
  tao_e2e_rx_t rx_;
};

TEST_F(E2eRx, InSequenceFramesAreOkIncludingTheCounterWrap) {
  auto s = sync_stream(600);  // wraps 255 -> 0 twice
  for (auto &f : s) ASSERT_EQ(check(f), TAO_E2E_OK);
  EXPECT_EQ(n(TAO_E2E_OK), 600u);
  EXPECT_EQ(rx_.total.lost, 0u);
}

TEST_F(E2eRx, EverySingleBitFlipIsCorrupted) {
  auto s = sync_stream(1);
  // CRC-16 detects every single-bit error; flipping any bit of the payload must be caught.
  for (unsigned bit = 0; bit < 8u * s[0].len; ++bit) {
    canfd_frame f = s[0];
    f.data[bit / 8] = static_cast<uint8_t>(f.data[bit / 8] ^ (1u << (bit % 8)));
    EXPECT_EQ(check(f), TAO_E2E_CORRUPTED) << "bit " << bit;
  }
  EXPECT_EQ(n(TAO_E2E_CORRUPTED), 8u * s[0].len);
  EXPECT_EQ(check(s[0]), TAO_E2E_OK) << "corrupted frames must not advance the counter state";
}

TEST_F(E2eRx, APayloadUnderTheWrongIdIsCorrupted) {
  // Same layout, other ID: the data ID in the CRC catches the masquerade.
  tao_e2e_tx_t tx;
  tao_e2e_tx_init(&tx);
  canfd_frame f{};
  tao_can_heartbeat_t h{TAO_CAN_NODE_OPERATIONAL, 1234};
  ASSERT_EQ(tao_can_encode_heartbeat(&tx, TAO_CAN_NODE_FW, &h, &f), TAO_CAN_MSG_OK);
  f.can_id = G1_ARM_HEARTBEAT_ROBOT_FRAME_ID;
  EXPECT_EQ(check(f), TAO_E2E_CORRUPTED);
}

TEST_F(E2eRx, RepeatedFramesAreDroppedAndCounted) {
  auto s = sync_stream(3);
  EXPECT_EQ(check(s[0]), TAO_E2E_OK);
  EXPECT_EQ(check(s[0]), TAO_E2E_REPEATED);
  EXPECT_EQ(check(s[1]), TAO_E2E_OK);
  EXPECT_EQ(check(s[1]), TAO_E2E_REPEATED);
  EXPECT_EQ(check(s[1]), TAO_E2E_REPEATED);
  EXPECT_EQ(check(s[2]), TAO_E2E_OK);
  EXPECT_EQ(n(TAO_E2E_REPEATED), 3u);
  EXPECT_EQ(rx_.total.count[TAO_E2E_REPEATED], 3u);
}

TEST_F(E2eRx, SkippedFramesAreAcceptedAndTheLossIsCounted) {
  auto s = sync_stream(200);
  EXPECT_EQ(check(s[0]), TAO_E2E_OK);
  EXPECT_EQ(check(s[3]), TAO_E2E_SKIPPED);  // 1, 2 lost
  EXPECT_EQ(check(s[4]), TAO_E2E_OK);
  EXPECT_EQ(check(s[4 + TAO_E2E_MAX_DELTA]), TAO_E2E_SKIPPED);  // the largest jump still taken as loss
  EXPECT_EQ(n(TAO_E2E_SKIPPED), 2u);
  EXPECT_EQ(rx_.per_msg[TAO_CAN_IDX_SYNC].lost, 2u + (TAO_E2E_MAX_DELTA - 1u));
  EXPECT_EQ(rx_.total.lost, rx_.per_msg[TAO_CAN_IDX_SYNC].lost);
}

TEST_F(E2eRx, ReorderedFramesAreOutOfOrderAndDropped) {
  auto s = sync_stream(6);
  EXPECT_EQ(check(s[0]), TAO_E2E_OK);
  EXPECT_EQ(check(s[2]), TAO_E2E_SKIPPED);
  EXPECT_EQ(check(s[1]), TAO_E2E_OUT_OF_ORDER);  // late arrival of the one we counted as lost
  EXPECT_EQ(check(s[3]), TAO_E2E_OK);
  EXPECT_EQ(check(s[5]), TAO_E2E_SKIPPED);
  EXPECT_EQ(check(s[4]), TAO_E2E_OUT_OF_ORDER);
  EXPECT_EQ(n(TAO_E2E_OUT_OF_ORDER), 2u);
}

TEST_F(E2eRx, ARestartedSenderIsResynchronisedAfterThreeInSequenceFrames) {
  auto s = sync_stream(100);
  for (int i = 0; i <= 90; ++i) ASSERT_EQ(check(s[static_cast<size_t>(i)]), TAO_E2E_OK);
  // The sender reboots: counters 0, 1, 2, 3 again (older than 90 by the counter arithmetic).
  EXPECT_EQ(check(s[0]), TAO_E2E_OUT_OF_ORDER);
  EXPECT_EQ(check(s[1]), TAO_E2E_OUT_OF_ORDER);
  EXPECT_EQ(check(s[2]), TAO_E2E_OK);
  EXPECT_EQ(check(s[3]), TAO_E2E_OK);
  EXPECT_EQ(rx_.per_msg[TAO_CAN_IDX_SYNC].resyncs, 1u);
  // Scattered old frames never add up to a resync.
  EXPECT_EQ(check(s[1]), TAO_E2E_OUT_OF_ORDER);
  EXPECT_EQ(check(s[0]), TAO_E2E_OUT_OF_ORDER);
  EXPECT_EQ(check(s[2]), TAO_E2E_OUT_OF_ORDER);
  EXPECT_EQ(rx_.per_msg[TAO_CAN_IDX_SYNC].resyncs, 1u);
}

TEST_F(E2eRx, WrongLengthClassicalAndUnknownFramesAreRejected) {
  auto s = sync_stream(1);
  canfd_frame f = s[0];
  f.len = 12;
  EXPECT_EQ(check(f), TAO_E2E_WRONG_LENGTH);
  f = s[0];
  f.flags = 0;  // a classical CAN frame under an FD message ID
  EXPECT_EQ(check(f), TAO_E2E_WRONG_LENGTH);
  f = s[0];
  f.can_id = 0x123;
  EXPECT_EQ(check(f), TAO_E2E_UNKNOWN_ID);
  f.can_id = G1_ARM_SYNC_FRAME_ID | CAN_EFF_FLAG;
  EXPECT_EQ(check(f), TAO_E2E_UNKNOWN_ID);
  f.can_id = G1_ARM_SYNC_FRAME_ID | CAN_RTR_FLAG;
  EXPECT_EQ(check(f), TAO_E2E_UNKNOWN_ID);
  EXPECT_EQ(n(TAO_E2E_WRONG_LENGTH), 2u);
  EXPECT_EQ(rx_.total.count[TAO_E2E_UNKNOWN_ID], 3u);
  EXPECT_EQ(check(s[0]), TAO_E2E_OK) << "rejected frames must not touch the counter state";
}

TEST_F(E2eRx, ChannelsAreIndependentPerId) {
  tao_e2e_tx_t tx;
  tao_e2e_tx_init(&tx);
  canfd_frame a{}, b{};
  tao_can_heartbeat_t h{TAO_CAN_NODE_OPERATIONAL, 1};
  ASSERT_EQ(tao_can_encode_heartbeat(&tx, TAO_CAN_NODE_FW, &h, &a), TAO_CAN_MSG_OK);
  ASSERT_EQ(tao_can_encode_heartbeat(&tx, TAO_CAN_NODE_ROBOT, &h, &b), TAO_CAN_MSG_OK);
  EXPECT_EQ(a.data[2], 0);
  EXPECT_EQ(b.data[2], 0) << "each ID has its own counter";
  EXPECT_EQ(check(a), TAO_E2E_OK);
  EXPECT_EQ(check(b), TAO_E2E_OK);
}

TEST(CanE2e, StatusNamesAreDistinct) {
  for (int i = 0; i < TAO_E2E_NSTATUS; ++i) {
    for (int j = i + 1; j < TAO_E2E_NSTATUS; ++j) {
      EXPECT_STRNE(tao_e2e_status_str(static_cast<tao_e2e_status_t>(i)),
                   tao_e2e_status_str(static_cast<tao_e2e_status_t>(j)));
    }
  }
}

}  // namespace
