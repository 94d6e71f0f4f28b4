// The C engine on its own: checksum and noise reference values, deterministic chunks, and the loader rejecting
// truncated, corrupted and mismatched weight files with a message (run under ASan+UBSan in the sanitizer build).
// Agreement with torch is tested from Python (tests/host_policy/test_equivalence.py).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "tao/infer.h"

// Allocation counting for the release build: this program's malloc family interposes glibc's and counts calls
// while g_count_allocs is set (ASan brings its own allocator, so there the check is compiled out).
#if !defined(__SANITIZE_ADDRESS__)
#define TAO_COUNT_ALLOCS 1
extern "C" {
void *__libc_malloc(size_t);
void *__libc_calloc(size_t, size_t);
void *__libc_realloc(void *, size_t);
void *__libc_memalign(size_t, size_t);
}
static bool g_count_allocs = false;
static int g_allocs = 0;
static size_t g_alloc_bytes = 0;
static void count_alloc(size_t bytes) {
  if (!g_count_allocs) return;
  g_allocs++;
  g_alloc_bytes += bytes;
}
extern "C" void *malloc(size_t n) {
  count_alloc(n);
  return __libc_malloc(n);
}
extern "C" void *calloc(size_t n, size_t m) {
  count_alloc(n * m);
  return __libc_calloc(n, m);
}
extern "C" void *realloc(void *p, size_t n) {
  count_alloc(n);
  return __libc_realloc(p, n);
}
extern "C" void *aligned_alloc(size_t a, size_t n) {
  count_alloc(n);
  return __libc_memalign(a, n);
}
#endif

namespace {

constexpr size_t kHeader = 40, kConfigWords = 27, kEntry = 96;
constexpr size_t kTable = kHeader + 4 * kConfigWords;
const char *const kVariants[] = {"noforce", "ffilm", "depost", "fvlmoe"};

std::vector<uint8_t> ReadFixture(const std::string &variant) {
  std::ifstream f(std::string(TAO_INFER_FIXTURES) + "/tiny/" + variant + ".taow", std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), {});
}

void PutU32(std::vector<uint8_t> &b, size_t at, uint32_t v) {
  for (int i = 0; i < 4; i++) b[at + i] = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t GetU32(const std::vector<uint8_t> &b, size_t at) {
  return b[at] | b[at + 1] << 8 | b[at + 2] << 16 | static_cast<uint32_t>(b[at + 3]) << 24;
}
void FixCrc(std::vector<uint8_t> &b) { PutU32(b, b.size() - 4, tao_infer_crc32(b.data(), b.size() - 4)); }

struct Loaded {
  tao_infer_t *eng = nullptr;
  tao_infer_status_t st = TAO_INFER_OK;
  std::string err;
};
Loaded Load(const std::vector<uint8_t> &b, const tao_infer_config_t *expect = nullptr) {
  Loaded l;
  char err[512] = "unset";
  l.eng = tao_infer_load(b.data(), b.size(), expect, &l.st, err, sizeof err);
  l.err = err;
  return l;
}

// A valid observation for the engine's configuration, deterministic in `seed`.
struct Obs {
  std::vector<float> images, wrench, hist, state;
  std::vector<int32_t> text;
  tao_infer_obs_t view;
  Obs(const tao_infer_config_t &c, unsigned seed) {
    std::mt19937 r(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    images.resize(size_t{c.n_cams} * c.img_c * c.img_h * c.img_w);
    for (auto &x : images) x = u(r);
    wrench.resize(c.wrench_dim);
    hist.resize(size_t{c.hist_h} * c.wrench_dim);
    state.resize(c.state_dim);
    for (auto *v : {&wrench, &hist, &state})
      for (auto &x : *v) x = 2.0f * u(r) - 1.0f;
    text.resize(c.text_len);
    for (auto &t : text) t = static_cast<int32_t>(r() % c.vocab);
    view = {images.data(), images.size(), text.data(), text.size(), wrench.data(), wrench.size(),
            hist.data(),   hist.size(),   state.data(), state.size()};
  }
};

struct Chunk {
  std::vector<float> a, f;
  float p = -1.0f;
  tao_infer_out_t view;
  explicit Chunk(const tao_infer_config_t &c)
      : a(size_t{c.chunk_k} * c.act_dim, 99.0f), f(size_t{c.chunk_k} * c.wrench_dim, 99.0f) {
    view = {a.data(), a.size(), f.data(), f.size(), &p};
  }
};

TEST(Crc32, MatchesTheStandardCheckValue) {
  const char *s = "123456789";  // CRC-32/ISO-HDLC check value from the CRC catalogue
  EXPECT_EQ(tao_infer_crc32(reinterpret_cast<const uint8_t *>(s), 9), 0xCBF43926u);
}

// The table-driven CRC (eight bytes a step) against the definition, one bit at a time: every length around the
// step size and every start alignment, so the eight-byte steps and the byte tail both count.
TEST(Crc32, EqualsTheBitwiseDefinitionAtEveryLengthAndAlignment) {
  std::mt19937 r(5);
  std::vector<uint8_t> buf(200);
  for (auto &x : buf) x = static_cast<uint8_t>(r());
  for (size_t at = 0; at < 8; at++)
    for (size_t n = 0; n + at <= buf.size(); n++) {
      uint32_t c = 0xFFFFFFFFu;
      for (size_t i = 0; i < n; i++) {
        c ^= buf[at + i];
        for (int b = 0; b < 8; b++) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
      }
      ASSERT_EQ(tao_infer_crc32(buf.data() + at, n), c ^ 0xFFFFFFFFu) << "length " << n << " at " << at;
    }
}

TEST(Noise, IsStandardNormalAndReproducible) {
  constexpr size_t kN = 200000;
  std::vector<float> a(kN), b(kN), c(kN);
  tao_infer_noise(42, a.data(), kN);
  tao_infer_noise(42, b.data(), kN);
  tao_infer_noise(43, c.data(), kN);
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), kN * sizeof(float)));
  EXPECT_NE(0, std::memcmp(a.data(), c.data(), kN * sizeof(float)));
  double m = 0, v = 0;
  for (float x : a) m += x;
  m /= kN;
  for (float x : a) v += (x - m) * (x - m);
  v /= kN;
  // Standard errors: mean 1/sqrt(N) = 0.0022, variance sqrt(2/N) = 0.0032; 5 sigma bounds.
  EXPECT_NEAR(m, 0.0, 0.012);
  EXPECT_NEAR(v, 1.0, 0.016);
}

TEST(Run, EveryFusionGivesTheSameChunkForTheSameSeed) {
  for (const char *v : kVariants) {
    SCOPED_TRACE(v);
    auto l = Load(ReadFixture(v));
    ASSERT_NE(l.eng, nullptr) << l.err;
    const tao_infer_config_t &c = *tao_infer_config(l.eng);
    Obs obs(c, 7);
    Chunk x(c), y(c), z(c);
    ASSERT_EQ(TAO_INFER_OK, tao_infer_run(l.eng, &obs.view, 5, &x.view));
    ASSERT_EQ(TAO_INFER_OK, tao_infer_run(l.eng, &obs.view, 5, &y.view));
    ASSERT_EQ(TAO_INFER_OK, tao_infer_run(l.eng, &obs.view, 6, &z.view));
    EXPECT_EQ(0, std::memcmp(x.a.data(), y.a.data(), x.a.size() * sizeof(float)));
    EXPECT_EQ(0, std::memcmp(x.f.data(), y.f.data(), x.f.size() * sizeof(float)));
    EXPECT_EQ(x.p, y.p);
    EXPECT_NE(0, std::memcmp(x.a.data(), z.a.data(), x.a.size() * sizeof(float)));  // noise matters
    EXPECT_EQ(x.p, z.p);  // p_c does not depend on the flow noise
    EXPECT_GT(x.p, 0.0f);
    EXPECT_LT(x.p, 1.0f);
    for (float e : x.a) EXPECT_TRUE(std::isfinite(e));
    tao_infer_free(l.eng);
  }
}

TEST(Run, AChunkAllocatesNothing) {
#ifndef TAO_COUNT_ALLOCS
  GTEST_SKIP() << "allocation counting needs glibc's allocator (not under ASan)";
#endif
  auto l = Load(ReadFixture("fvlmoe"));
  ASSERT_NE(l.eng, nullptr) << l.err;
  const tao_infer_config_t &c = *tao_infer_config(l.eng);
  Obs obs(c, 3);
  Chunk x(c);
  ASSERT_EQ(TAO_INFER_OK, tao_infer_run(l.eng, &obs.view, 1, &x.view));
#ifdef TAO_COUNT_ALLOCS
  g_allocs = 0;
  g_count_allocs = true;
  int failures = 0;
  for (uint64_t seed = 0; seed < 20; seed++) failures += tao_infer_run(l.eng, &obs.view, seed, &x.view) != TAO_INFER_OK;
  g_count_allocs = false;
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(g_allocs, 0);
  // the counter itself works: loading allocates
  g_count_allocs = true;
  auto again = Load(ReadFixture("noforce"));
  g_count_allocs = false;
  EXPECT_GT(g_allocs, 0);
  tao_infer_free(again.eng);
#endif
  tao_infer_free(l.eng);
}

TEST(Run, BadObservationsGiveAZeroChunkAndAnError) {
  auto l = Load(ReadFixture("ffilm"));
  ASSERT_NE(l.eng, nullptr) << l.err;
  const tao_infer_config_t &c = *tao_infer_config(l.eng);
  {
    Obs obs(c, 1);
    obs.wrench[2] = NAN;
    Chunk x(c);
    EXPECT_EQ(TAO_INFER_E_INPUT, tao_infer_run(l.eng, &obs.view, 1, &x.view));
    for (float e : x.a) EXPECT_EQ(e, 0.0f);
    EXPECT_EQ(x.p, 0.0f);  // safe state: no contact
  }
  {
    Obs obs(c, 1);
    obs.text[0] = static_cast<int32_t>(c.vocab);
    Chunk x(c);
    EXPECT_EQ(TAO_INFER_E_INPUT, tao_infer_run(l.eng, &obs.view, 1, &x.view));
  }
  {
    Obs obs(c, 1);
    obs.view.state_len -= 1;
    Chunk x(c);
    EXPECT_EQ(TAO_INFER_E_ARG, tao_infer_run(l.eng, &obs.view, 1, &x.view));
  }
  tao_infer_free(l.eng);
}

TEST(Run, AbsurdWeightsThatOverflowGiveTheSafeStateAndAnError) {
  auto b = ReadFixture("noforce");
  const uint32_t data_offset = GetU32(b, 24);
  uint32_t n0 = 1;  // elements of the first tensor
  for (uint32_t d = 0; d < GetU32(b, kTable + 68); d++) n0 *= GetU32(b, kTable + 72 + 4 * d);
  float huge = 3e38f;  // finite, so the loader must accept it; the activations overflow to inf and NaN
  uint32_t bits;
  std::memcpy(&bits, &huge, 4);
  for (uint32_t i = 0; i < n0; i++) PutU32(b, data_offset + 4 * i, bits);
  FixCrc(b);
  auto l = Load(b);
  ASSERT_NE(l.eng, nullptr) << l.err;
  const tao_infer_config_t &c = *tao_infer_config(l.eng);
  Obs obs(c, 1);
  Chunk x(c);
  EXPECT_EQ(TAO_INFER_E_NUMERIC, tao_infer_run(l.eng, &obs.view, 1, &x.view));
  EXPECT_EQ(x.p, 0.0f);
  for (float e : x.a) EXPECT_EQ(e, 0.0f);
  tao_infer_free(l.eng);
}

TEST(Load, TruncatedFilesAreRejectedWithAMessage) {
  const auto full = ReadFixture("fvlmoe");
  ASSERT_GT(full.size(), 1000u);
  for (size_t n = 0; n < full.size(); n += (n < 4096 ? 1 : 61)) {
    std::vector<uint8_t> b(full.begin(), full.begin() + static_cast<long>(n));
    b.reserve(1);  // a valid pointer even for n = 0
    auto l = Load(b);
    ASSERT_EQ(l.eng, nullptr) << n;
    ASSERT_NE(l.st, TAO_INFER_OK);
    ASSERT_FALSE(l.err.empty());
  }
  auto l = Load(std::vector<uint8_t>(full.begin(), full.end() - 1));
  EXPECT_NE(l.err.find("truncated"), std::string::npos) << l.err;
}

TEST(Load, EverySingleBitFlipFailsTheChecksum) {
  const auto full = ReadFixture("depost");
  std::mt19937 r(3);
  for (int i = 0; i < 400; i++) {
    auto b = full;
    const size_t at = 40 + r() % (b.size() - 44);  // past the size field: the checksum must catch it
    b[at] ^= static_cast<uint8_t>(1u << (r() % 8));
    auto l = Load(b);
    ASSERT_EQ(l.eng, nullptr);
    EXPECT_EQ(l.st, TAO_INFER_E_CHECKSUM) << at << ": " << l.err;
  }
}

// Seeded mutation fuzzing behind a valid checksum: reaches every validator. Each outcome is a clean rejection with a
// message, or an engine that computes a finite chunk.
TEST(Load, MutatedFilesWithAValidChecksumNeverCrash) {
  for (const char *v : kVariants) {
    const auto full = ReadFixture(v);
    const size_t n_tensors = GetU32(full, 16);
    const size_t meta_end = kTable + kEntry * n_tensors;
    std::mt19937 r(11);
    int rejected = 0;
    for (int i = 0; i < 400; i++) {
      auto b = full;
      const int n_mut = 1 + static_cast<int>(r() % 4);
      for (int j = 0; j < n_mut; j++) {
        const size_t at = (r() % 10 < 8) ? r() % meta_end : r() % (b.size() - 4);  // mostly header + table
        switch (r() % 3) {
          case 0: b[at] ^= static_cast<uint8_t>(1u << (r() % 8)); break;
          case 1: b[at] = static_cast<uint8_t>(r()); break;
          default: b[at] = (r() % 2) ? 0xFF : 0x00; break;
        }
      }
      FixCrc(b);
      auto l = Load(b);
      if (!l.eng) {
        ASSERT_NE(l.st, TAO_INFER_OK);
        ASSERT_FALSE(l.err.empty());
        rejected++;
        continue;
      }
      const tao_infer_config_t &c = *tao_infer_config(l.eng);
      if (size_t{c.n_cams} * c.img_c * c.img_h * c.img_w < (1u << 20)) {
        Obs obs(c, 2);
        Chunk x(c);
        const tao_infer_status_t rs = tao_infer_run(l.eng, &obs.view, 1, &x.view);
        if (rs == TAO_INFER_OK) {
          for (float e : x.a) ASSERT_TRUE(std::isfinite(e));
        } else {  // absurd but finite weights may overflow: reported, with the safe state
          ASSERT_EQ(rs, TAO_INFER_E_NUMERIC);
          ASSERT_EQ(x.p, 0.0f);
          for (float e : x.a) ASSERT_EQ(e, 0.0f);
        }
      }
      tao_infer_free(l.eng);
    }
    EXPECT_GT(rejected, 200) << v;  // most mutations of the metadata must be caught
  }
}

// A configuration word that asks for a much larger network than the tensors carry is refused before the weights
// and the arena are allocated: a small file cannot make the loader allocate (and zero) what it does not hold.
TEST(Load, AConfigurationTheTensorsDoNotMatchIsRefusedBeforeAllocating) {
#ifndef TAO_COUNT_ALLOCS
  GTEST_SKIP() << "allocation counting needs glibc's allocator (not under ASan)";
#else
  auto b = ReadFixture("ffilm");
  PutU32(b, kHeader + 4 * 14, GetU32(b, kHeader + 4 * 14) * 64);  // d_ff: 64 times wider MLPs
  FixCrc(b);
  g_alloc_bytes = 0;
  g_count_allocs = true;
  auto l = Load(b);
  g_count_allocs = false;
  EXPECT_EQ(l.st, TAO_INFER_E_TENSOR) << l.err;
  EXPECT_NE(l.err.find("shape"), std::string::npos) << l.err;
  EXPECT_LT(g_alloc_bytes, b.size()) << "the tensor table's bookkeeping only";
  // the same count on the file as written: loading it allocates the network (so the bound above can fail)
  const auto good = ReadFixture("ffilm");
  g_alloc_bytes = 0;
  g_count_allocs = true;
  auto ok = Load(good);
  g_count_allocs = false;
  ASSERT_NE(ok.eng, nullptr) << ok.err;
  EXPECT_GT(g_alloc_bytes, good.size());
  tao_infer_free(ok.eng);
#endif
}

TEST(Load, MismatchedFilesAreRejectedWithTheReason) {
  const auto good = ReadFixture("ffilm");
  {  // the caller expects another network
    auto l = Load(good);
    ASSERT_NE(l.eng, nullptr) << l.err;
    tao_infer_config_t want = *tao_infer_config(l.eng);
    tao_infer_free(l.eng);
    want.d_model *= 2;
    auto m = Load(good, &want);
    EXPECT_EQ(m.eng, nullptr);
    EXPECT_EQ(m.st, TAO_INFER_E_CONFIG);
    EXPECT_NE(m.err.find("d_model"), std::string::npos) << m.err;
  }
  {  // configuration says another width than the tensors have
    auto b = good;
    PutU32(b, kHeader + 4 * 12, GetU32(b, kHeader + 4 * 12) + 2);  // d_model
    FixCrc(b);
    auto l = Load(b);
    EXPECT_EQ(l.eng, nullptr);
    EXPECT_EQ(l.st, TAO_INFER_E_TENSOR);
    EXPECT_NE(l.err.find("shape"), std::string::npos) << l.err;
  }
  {  // configuration says another fusion than the tensors are for
    auto b = good;
    PutU32(b, kHeader, 0);  // variant: no-force
    FixCrc(b);
    auto l = Load(b);
    EXPECT_EQ(l.eng, nullptr);
    EXPECT_EQ(l.st, TAO_INFER_E_TENSOR) << l.err;
  }
  {  // a future version
    auto b = good;
    PutU32(b, 8, 2);
    FixCrc(b);
    auto l = Load(b);
    EXPECT_EQ(l.st, TAO_INFER_E_VERSION) << l.err;
  }
  {  // entry 1 under entry 0's name (backbone.conv1.bias as .weight): the name bound first is there twice
    auto b = good;
    std::memcpy(&b[kTable + kEntry], &b[kTable], 64);
    FixCrc(b);
    auto l = Load(b);
    EXPECT_EQ(l.st, TAO_INFER_E_TENSOR);
    EXPECT_NE(l.err.find("appears twice"), std::string::npos) << l.err;
  }
  {  // a renamed tensor is missing
    auto b = good;
    b[kTable + 0] = 'X';
    FixCrc(b);
    auto l = Load(b);
    EXPECT_EQ(l.st, TAO_INFER_E_TENSOR);
    EXPECT_NE(l.err.find("missing"), std::string::npos) << l.err;
  }
  {  // a non-finite weight
    auto b = good;
    const uint64_t data_offset = GetU32(b, 24);
    PutU32(b, data_offset, 0x7FC00000u);  // NaN in the first tensor
    FixCrc(b);
    auto l = Load(b);
    EXPECT_EQ(l.st, TAO_INFER_E_TENSOR);
    EXPECT_NE(l.err.find("finite"), std::string::npos) << l.err;
  }
  {  // not a weight file at all
    std::vector<uint8_t> b(256, 'a');
    auto l = Load(b);
    EXPECT_EQ(l.st, TAO_INFER_E_FORMAT);
    EXPECT_NE(l.err.find("magic"), std::string::npos) << l.err;
  }
}

}  // namespace
