// The LCM receive path's checks: every malformed chunk is rejected with the right reason, the bounds are the
// core's, and a seeded mutation fuzz of pre-check + lcm decode + envelope + check never crashes (ASan build).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "tao/io_chunk.h"
#include "tao/io_chunk_lcm.h"
#include "tao/io_lcm.h"
#include "tao_chunk_t.h"

namespace {

constexpr int kFrames = 10;
constexpr int kRows = TAO_CHUNK_MAX_FRAMES + 6;  // room for a message with too many frames

struct ChunkMsg {
  double q[kRows][TAO_KIN_NJ];
  double w[kRows][6];
  double g[kRows];
  double *qrows[kRows];
  double *wrows[kRows];
  tao_chunk_t m{};
  ChunkMsg(int64_t seq = 1, int8_t arm = 0) {
    for (int k = 0; k < kRows; ++k) {
      for (int j = 0; j < TAO_KIN_NJ; ++j) q[k][j] = 0.01 * k + 0.1 * j;
      for (int j = 0; j < 6; ++j) w[k][j] = j == 2 ? -5.0 : 0.0;
      g[k] = 0.002 * k;  // a closing gripper [m]
      qrows[k] = q[k];
      wrows[k] = w[k];
    }
    m.utime = 1000 * seq;
    m.seq = seq;
    m.obs_utime = 900 * seq;
    m.obs_cycle = seq;
    m.arm = arm;
    m.frame_period_us = 33333;
    m.num_frames = kFrames;
    m.num_joints = TAO_KIN_NJ;
    m.q_target = qrows;
    m.wrench_d = wrows;
    m.gripper = g;
    m.p_contact = 0.7;
    m.model_id = const_cast<char *>("test");
  }
  std::vector<unsigned char> encode() const {
    std::vector<unsigned char> b(static_cast<size_t>(tao_chunk_t_encoded_size(&m)));
    EXPECT_GT(tao_chunk_t_encode(b.data(), 0, static_cast<int>(b.size()), &m), 0);
    return b;
  }
};

// The receive path after decoding: the message into the envelope, then the check.
io_chunk_reason_t check(const ChunkMsg &c, io_chunk_history_t *h, io_chunk_t *out, int arm = 0) {
  io_chunk_from_lcm(&c.m, out);
  return io_chunk_check(out, arm, h);
}

TEST(IoChunk, AValidChunkIsTheCoresChunkFieldForField) {
  ChunkMsg c;
  io_chunk_history_t h;
  io_chunk_history_init(&h);
  io_chunk_t out;
  ASSERT_EQ(check(c, &h, &out), IO_CHUNK_OK);
  EXPECT_EQ(out.utime, 1000);
  EXPECT_EQ(out.arm, 0);
  EXPECT_STREQ(out.model_id, "test");
  const tao_core_chunk_t &k = out.chunk;
  EXPECT_EQ(k.seq, 1);
  EXPECT_EQ(k.t_obs_us, 900) << "frame 0 belongs to the observation's time";
  EXPECT_EQ(k.obs_cycle, 1);
  EXPECT_EQ(k.num_frames, kFrames);
  EXPECT_EQ(k.num_joints, TAO_KIN_NJ);
  EXPECT_EQ(k.frame_period_us, 33333);
  EXPECT_EQ(k.p_contact, 0.7);
  EXPECT_EQ(std::memcmp(k.q_target[3], c.q[3], sizeof c.q[3]), 0);
  EXPECT_EQ(std::memcmp(k.wrench_d[9], c.w[9], sizeof c.w[9]), 0);
  EXPECT_EQ(std::memcmp(k.gripper, c.g, sizeof(double) * kFrames), 0);
  EXPECT_EQ(k.gripper[kFrames], 0.0) << "the column beyond K is zero";
  EXPECT_EQ(k.q_target[kFrames][0], 0.0) << "frames beyond K are zero";
  EXPECT_EQ(h.last_seq, 1);
}

TEST(IoChunk, TheRecordEncodesTheChunkAsReceived) {
  ChunkMsg c;
  io_chunk_t e;
  io_chunk_from_lcm(&c.m, &e);
  double *rq[TAO_CHUNK_MAX_FRAMES], *rw[TAO_CHUNK_MAX_FRAMES];
  tao_chunk_t back = io_chunk_to_lcm(&e, rq, rw);
  std::vector<unsigned char> a = c.encode(), b(static_cast<size_t>(tao_chunk_t_encoded_size(&back)));
  ASSERT_GT(tao_chunk_t_encode(b.data(), 0, static_cast<int>(b.size()), &back), 0);
  EXPECT_EQ(a, b) << "LCM -> io_chunk_t -> LCM is the identity on a valid chunk";
}

TEST(IoChunk, NanOrInfAnywhereIsRejectedAsNonFinite) {
  const double bad[] = {std::nan(""), std::numeric_limits<double>::infinity()};
  for (double b : bad) {
    for (int where = 0; where < 4; ++where) {
      ChunkMsg c;
      if (where == 0) c.q[kFrames - 1][6] = b;
      if (where == 1) c.w[0][5] = b;
      if (where == 2) c.m.p_contact = b;
      if (where == 3) c.g[kFrames - 1] = b;
      io_chunk_history_t h;
      io_chunk_history_init(&h);
      io_chunk_t out;
      EXPECT_EQ(check(c, &h, &out), IO_CHUNK_REJ_NONFINITE) << where;
      EXPECT_EQ(h.last_seq, -1) << "a reject must not advance the history";
    }
  }
}

TEST(IoChunk, WrongSizesAreRejected) {
  io_chunk_history_t h;
  io_chunk_history_init(&h);
  io_chunk_t out;
  ChunkMsg c;
  c.m.num_joints = 6;
  EXPECT_EQ(check(c, &h, &out), IO_CHUNK_REJ_SIZE);
  c.m.num_joints = TAO_KIN_NJ;
  c.m.num_frames = 0;
  EXPECT_EQ(check(c, &h, &out), IO_CHUNK_REJ_SIZE);
  c.m.num_frames = TAO_CHUNK_MAX_FRAMES + 1;  // the rows exist: only the first MAX_FRAMES are copied
  EXPECT_EQ(check(c, &h, &out), IO_CHUNK_REJ_SIZE);
  EXPECT_EQ(out.chunk.num_frames, TAO_CHUNK_MAX_FRAMES + 1) << "the envelope keeps the count as received";
  c.m.num_frames = TAO_CHUNK_MAX_FRAMES;
  EXPECT_EQ(check(c, &h, &out), IO_CHUNK_OK);
}

TEST(IoChunk, OutOfRangeFieldsAreRejected) {
  io_chunk_history_t h;
  io_chunk_history_init(&h);
  io_chunk_t out;
  ChunkMsg c;
  c.m.p_contact = 1.5;
  EXPECT_EQ(check(c, &h, &out), IO_CHUNK_REJ_RANGE);
  c.m.p_contact = 0.5;
  c.m.frame_period_us = 0;
  EXPECT_EQ(check(c, &h, &out), IO_CHUNK_REJ_RANGE);
  c.m.frame_period_us = 33333;
  EXPECT_EQ(check(c, &h, &out, /*arm on this channel*/ 1), IO_CHUNK_REJ_RANGE) << "right-arm chunk on LEFT";
  c.m.obs_cycle = -1;
  EXPECT_EQ(check(c, &h, &out), IO_CHUNK_REJ_RANGE);
}

// One set of bounds: the frame period is accepted in [1 ms, 1 s] by the io thread exactly where the core's
// reference processing accepts it, so every chunk that reaches the core is one it takes.
TEST(IoChunk, TheFramePeriodBoundsAreTheCoresAtBothEnds) {
  const tao_refproc_params_t rp{267.0, 5, 0.1, 0.1, 1};
  double q_min[TAO_KIN_NJ], q_max[TAO_KIN_NJ];
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    q_min[j] = -3.0;
    q_max[j] = 3.0;
  }
  const struct {
    int32_t period_us;
    bool ok;
  } cases[] = {{0, false}, {1, false}, {TAO_CHUNK_PERIOD_MIN_US - 1, false}, {TAO_CHUNK_PERIOD_MIN_US, true},
               {33333, true}, {TAO_CHUNK_PERIOD_MAX_US, true}, {TAO_CHUNK_PERIOD_MAX_US + 1, false}};
  static_assert(TAO_CHUNK_PERIOD_MIN_US == 1000 && TAO_CHUNK_PERIOD_MAX_US == 1000000, "the stated bounds");
  for (const auto &tc : cases) {
    ChunkMsg c;
    c.m.frame_period_us = tc.period_us;
    io_chunk_history_t h;
    io_chunk_history_init(&h);
    io_chunk_t out;
    EXPECT_EQ(check(c, &h, &out), tc.ok ? IO_CHUNK_OK : IO_CHUNK_REJ_RANGE) << tc.period_us;
    tao_refproc_state_t ref;
    ASSERT_EQ(tao_refproc_init(&ref, &rp, 0.001), 0);
    const tao_refproc_result_t r = tao_refproc_offer(&ref, &out.chunk, out.chunk.t_obs_us, q_min, q_max);
    EXPECT_EQ(r, tc.ok ? TAO_REFPROC_ACCEPTED : TAO_REFPROC_REJECT_INVALID) << tc.period_us;
  }
}

TEST(IoChunk, TimeGoingBackwardsOrARepeatedSeqIsRejected) {
  io_chunk_history_t h;
  io_chunk_history_init(&h);
  io_chunk_t out;
  ASSERT_EQ(check(ChunkMsg(5), &h, &out), IO_CHUNK_OK);
  // the accepted chunk once more (a lockstep policy answering a re-sent request): a repeat, not time
  EXPECT_EQ(check(ChunkMsg(5), &h, &out), IO_CHUNK_REJ_REPEAT) << "repeat";
  ChunkMsg same_seq(5);
  same_seq.m.utime += 1;  // another chunk under the same seq
  EXPECT_EQ(check(same_seq, &h, &out), IO_CHUNK_REJ_TIME) << "seq repeated";
  ChunkMsg same_seq_obs(5);
  same_seq_obs.m.obs_utime -= 1;
  EXPECT_EQ(check(same_seq_obs, &h, &out), IO_CHUNK_REJ_TIME) << "seq repeated, older observation";
  EXPECT_EQ(check(ChunkMsg(4), &h, &out), IO_CHUNK_REJ_TIME) << "older";
  ChunkMsg c(6);
  c.m.utime = 1;  // newer seq but clock went backwards
  EXPECT_EQ(check(c, &h, &out), IO_CHUNK_REJ_TIME);
  EXPECT_EQ(check(ChunkMsg(6), &h, &out), IO_CHUNK_OK);
}

TEST(IoChunk, PrecheckCatchesHugeCountsBeforeTheDecoderAllocatesByThem) {
  ChunkMsg c;
  std::vector<unsigned char> b = c.encode();
  EXPECT_EQ(io_chunk_precheck(b.data(), b.size()), IO_CHUNK_OK);
  // num_frames sits at byte 45 (big endian): 0x7fffffff would make lcm's decoder malloc 16 GiB of row pointers.
  std::vector<unsigned char> huge = b;
  huge[45] = 0x7f; huge[46] = 0xff; huge[47] = 0xff; huge[48] = 0xff;
  EXPECT_EQ(io_chunk_precheck(huge.data(), huge.size()), IO_CHUNK_REJ_SIZE);
  std::vector<unsigned char> neg = b;
  neg[45] = 0xff;
  EXPECT_EQ(io_chunk_precheck(neg.data(), neg.size()), IO_CHUNK_REJ_SIZE);
  EXPECT_EQ(io_chunk_precheck(b.data(), b.size() - 40), IO_CHUNK_REJ_DECODE) << "truncated";
  EXPECT_EQ(io_chunk_precheck(b.data(), 10), IO_CHUNK_REJ_DECODE);
  std::vector<unsigned char> longer = b;
  longer.push_back(0);
  EXPECT_EQ(io_chunk_precheck(longer.data(), longer.size()), IO_CHUNK_REJ_DECODE) << "trailing bytes";
  // The model_id length prefix: a negative value makes lcm's own decoder memcpy() gigabytes.
  std::vector<unsigned char> badstr = b;
  badstr[b.size() - 5 - 4] = 0x84;
  EXPECT_EQ(io_chunk_precheck(badstr.data(), badstr.size()), IO_CHUNK_REJ_DECODE);
}

// Seeded mutation fuzz of the whole receive path (pre-check -> lcm decode -> check): no crash, no leak, no UB
// (the ASan+UBSan build runs it too), and every accepted chunk is finite and in range.
TEST(IoChunk, MutationFuzzOfTheReceivePathNeverCrashesOrAcceptsGarbage) {
  std::mt19937_64 rng(0x7a0f0dce);
  ChunkMsg c;
  const std::vector<unsigned char> seed = c.encode();
  int accepted = 0;
  constexpr int kIters = 100000;
  for (int it = 0; it < kIters; ++it) {
    std::vector<unsigned char> b = seed;
    int nflips = 1 + static_cast<int>(rng() % 8);
    for (int f = 0; f < nflips; ++f) b[rng() % b.size()] = static_cast<unsigned char>(rng());
    if (rng() % 4 == 0) b.resize(rng() % (b.size() + 1));
    if (io_chunk_precheck(b.data(), b.size()) != IO_CHUNK_OK) continue;
    tao_chunk_t m;
    if (tao_chunk_t_decode(b.data(), 0, static_cast<int>(b.size()), &m) < 0) continue;
    io_chunk_history_t h;
    io_chunk_history_init(&h);
    static io_chunk_t out;
    io_chunk_from_lcm(&m, &out);
    tao_chunk_t_decode_cleanup(&m);
    if (io_chunk_check(&out, 0, &h) == IO_CHUNK_OK) {
      ++accepted;
      const tao_core_chunk_t &k = out.chunk;
      ASSERT_TRUE(std::isfinite(k.p_contact) && k.p_contact >= 0.0 && k.p_contact <= 1.0);
      ASSERT_TRUE(k.num_frames >= 1 && k.num_frames <= TAO_CHUNK_MAX_FRAMES && k.num_joints == TAO_KIN_NJ);
      for (int f = 0; f < k.num_frames; ++f)
        for (int j = 0; j < TAO_KIN_NJ; ++j) ASSERT_TRUE(std::isfinite(k.q_target[f][j]));
    }
  }
  // Single-byte flips in doubles mostly keep them finite: some mutants must pass, or the fuzz tests nothing.
  EXPECT_GT(accepted, 0);
}

}  // namespace
