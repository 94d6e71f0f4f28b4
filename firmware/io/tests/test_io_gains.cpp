// The receive path of online gain changes: the raw pre-check catches what lcm's decoder would trust, and a seeded
// mutation fuzz of pre-check -> decode -> core check never crashes (ASan build) and never lets a non-finite or
// out-of-range value into force.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "tao/io_config.h"
#include "tao/io_gains_lcm.h"
#include "tao/io_loop.h"

namespace {

tao_gains_t Message(int64_t seq) {
  tao_gains_t m{};
  m.utime = 1000;
  m.seq = seq;
  m.arm = 0;
  for (int i = 0; i < 6; ++i) {
    m.M[i] = i < 3 ? 2.0 : 0.05;
    m.D[i] = i < 3 ? 150.0 : 2.0;
    m.K[i] = i < 3 ? 100.0 : 5.0;
  }
  m.eta = 0.5;
  m.blend_time = 0.5;
  m.ramp_s = 0.3;
  m.source = const_cast<char *>("test");
  return m;
}

std::vector<unsigned char> Encode(const tao_gains_t &m) {
  std::vector<unsigned char> b(static_cast<size_t>(tao_gains_t_encoded_size(&m)));
  EXPECT_GT(tao_gains_t_encode(b.data(), 0, static_cast<int>(b.size()), &m), 0);
  return b;
}

TEST(IoGains, PrecheckRefusesWhatTheDecoderWouldTrust) {
  const std::vector<unsigned char> b = Encode(Message(1));
  EXPECT_EQ(io_gains_precheck(b.data(), b.size()), 0);
  EXPECT_EQ(io_gains_precheck(b.data(), b.size() - 1), -1) << "truncated";
  EXPECT_EQ(io_gains_precheck(b.data(), 20), -1);
  std::vector<unsigned char> longer = b;
  longer.push_back(0);
  EXPECT_EQ(io_gains_precheck(longer.data(), longer.size()), -1) << "trailing bytes";
  std::vector<unsigned char> neg = b;
  neg[b.size() - 5 - 4] = 0x84;  // the source string's length prefix: negative
  EXPECT_EQ(io_gains_precheck(neg.data(), neg.size()), -1);
  std::vector<unsigned char> unterminated = b;
  unterminated.back() = 'x';
  EXPECT_EQ(io_gains_precheck(unterminated.data(), unterminated.size()), -1);
}

TEST(IoGains, MutationFuzzNeverPutsABadValueInForce) {
  tao_core_params_t p;
  char msg[256];
  ASSERT_EQ(io_config_load_arm(TAO_CONFIG_DIR "/default.toml", 0, &p, msg, sizeof msg), 0) << msg;
  static tao_core_t core;
  ASSERT_EQ(tao_core_init(&core, &p, msg, sizeof msg), 0) << msg;
  std::mt19937_64 rng(0x9a1c5eedULL);
  const std::vector<unsigned char> seed = Encode(Message(1));
  int decoded = 0, accepted = 0;
  for (int it = 0; it < 50000; ++it) {
    std::vector<unsigned char> b = seed;
    const int nflips = 1 + static_cast<int>(rng() % 6);
    for (int f = 0; f < nflips; ++f) b[rng() % b.size()] = static_cast<unsigned char>(rng());
    if (rng() % 4 == 0) b.resize(rng() % (b.size() + 1));
    if (io_gains_precheck(b.data(), b.size()) != 0) continue;
    tao_gains_t m;
    if (tao_gains_t_decode(b.data(), 0, static_cast<int>(b.size()), &m) < 0) continue;
    ++decoded;
    io_gains_t g;
    io_gains_fill(&m, &g);  // the receive path's own copy
    tao_gains_t_decode_cleanup(&m);
    tao_core_gains_t cg;
    fw_gains_to_core(&g, &cg);
    if (tao_core_gains_check(&core, &cg, nullptr, 0) != TAO_GAINS_ACCEPTED) continue;
    ++accepted;
    for (int i = 0; i < 6; ++i) {
      ASSERT_TRUE(std::isfinite(cg.set.M[i]) && cg.set.M[i] > 0.0);
      ASSERT_TRUE(std::isfinite(cg.set.D[i]) && cg.set.D[i] > 0.0);
      ASSERT_TRUE(std::isfinite(cg.set.K[i]) && cg.set.K[i] >= 0.0);
    }
    ASSERT_TRUE(cg.set.eta > 0.0 && cg.set.eta <= 1.0);
    ASSERT_TRUE(cg.set.blend_time >= p.dt && std::isfinite(cg.ramp_time) && cg.ramp_time >= p.dt);
  }
  EXPECT_GT(decoded, 1000);
  EXPECT_GT(accepted, 0) << "some mutants must pass, or the fuzz tests nothing";
}

}  // namespace
