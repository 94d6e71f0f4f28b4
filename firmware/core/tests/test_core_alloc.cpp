// No allocation after init: every allocator call of the process is counted while the core steps through
// free space, contact (admittance + IK), exit, chunk arrivals and faults.
#include <gtest/gtest.h>

#include "alloc_count.h"
#include "core_test_util.h"

namespace {

using namespace taotest;

TEST(CoreAlloc, StepNeverAllocates) {
  const tao_core_params_t p = DefaultParams(TAO_ARM_RIGHT);  // the loader may allocate: before counting
  tao_core_t core;
  char msg[256];
  ASSERT_EQ(tao_core_init(&core, &p, msg, sizeof(msg)), 0) << msg;
  PlaneWorld w(p);
  tao_pose_t T0;
  tao_kin_fk(&w.chain, kHome, p.ctrl_frame, &T0);
  w.plane_z = T0.p[2] - 0.005;
  const double wd[6] = {0, 0, 6.0, 0, 0, 0};
  tao_core_chunk_t chunks[8];
  for (int i = 0; i < 8; ++i) chunks[i] = HoldChunk(i + 1, 200000 * i, kHome, wd, i % 2 ? 1.0 : 0.0);
  chunks[5].q_target[2][1] = 1e9;  // one invalid chunk on the way
  tao_alloc_count_start();
  int contact_cycles = 0;
  for (int k = 0; k < 1600; ++k) {
    tao_core_input_t in;
    w.Input(&in, k % 200 == 0 ? &chunks[k / 200] : nullptr, TAO_CMD_ENABLE | (k == 10 ? static_cast<uint32_t>(TAO_CMD_REZERO) : 0u));
    if (k == 1500) in.joints.q[0] = 1e300;  // and a fault at the end
    tao_core_output_t out;
    tao_core_step(&core, &in, &out);
    w.Apply(out);
    contact_cycles += out.gate;
  }
  const long n = tao_alloc_count_stop();
  EXPECT_EQ(n, 0) << "counted by " << tao_alloc_count_method();
  EXPECT_GE(contact_cycles, 500);  // the admittance + IK path really ran (chunks 1, 3, 5 (invalid), 7: 3 x 200 minus the fault)
  // the counter itself works: an allocation while counting is seen
  tao_alloc_count_start();
  volatile char *probe = new char[64];
  probe[0] = 1;
  delete[] probe;
  EXPECT_GE(tao_alloc_count_stop(), 1) << "the counter misses allocations (" << tao_alloc_count_method() << ")";
}

}  // namespace
