// Shared by the cycle tests and the bench: the default configuration, a closed loop against a contact plane,
// and an output hash.
#ifndef TAO_CORE_TEST_UTIL_H
#define TAO_CORE_TEST_UTIL_H

#include <cstdint>
#include <string>

#include "tao/config.h"
#include "tao/core.h"

namespace taotest {

constexpr int kNJ = TAO_CORE_NJ;
constexpr int64_t kDtUs = 1000;  // 1 kHz
// Elbow bent, mid-range: well away from singularities and limits (the kinematics tests' home pose).
constexpr double kHome[kNJ] = {0.0, -0.6, 0.0, -1.2, 0.0, 0.4, 0.0};

// config/default.toml through the real loader (one source of truth for the defaults).
tao_config_t DefaultConfig();
tao_core_params_t DefaultParams(tao_arm_t arm);

// The arm and its world for closed-loop tests: an ideal position servo (the measured q is the previous cycle's
// q_cmd), a wrist sensor with bias and the tool's weight, and a horizontal contact plane (a spring of stiffness
// k_env [N/m] pushing +z on the controller point once it is below plane_z [m]).
struct PlaneWorld {
  tao_core_params_t p;
  tao_kin_chain_t chain;
  double q[kNJ];
  double bias[6] = {4.0, -3.0, 12.0, 0.2, -0.1, 0.05};  // [N, Nm] what the sensor reads at zero load
  double plane_z = -1e9;  // [m] (none)
  double k_env = 5000.0;  // [N/m]
  int64_t cycle = 0;
  int64_t t_us = 0;
  double f_env[3] = {0, 0, 0};  // last environment force on the tool [N], base frame
  double p_tcp[3] = {0, 0, 0};  // last controller point [m]

  explicit PlaneWorld(const tao_core_params_t &params);
  // The input of the next cycle: measured state at q, raw wrench from weight + plane + bias.
  void Input(tao_core_input_t *in, const tao_core_chunk_t *chunk, uint32_t commands);
  // The servo follows the command.
  void Apply(const tao_core_output_t &out);
};

// A chunk holding q_target constant with a constant desired wrench, frames at 30 Hz from t_obs.
tao_core_chunk_t HoldChunk(int64_t seq, int64_t t_obs_us, const double q[kNJ], const double wrench_d[6], double p_c);

uint64_t Fnv1a(const void *data, size_t n, uint64_t h = 1469598103934665603ull);

}  // namespace taotest
#endif
