#include "core_test_util.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace taotest {

tao_config_t DefaultConfig() {
  tao_config_t cfg;
  char err[512];
  if (tao_config_load_file(TAO_CONFIG_DIR "/default.toml", &cfg, err, sizeof(err)) != 0) {
    std::fprintf(stderr, "default config: %s\n", err);
    std::abort();
  }
  return cfg;
}

tao_core_params_t DefaultParams(tao_arm_t arm) { return DefaultConfig().arm[arm]; }

PlaneWorld::PlaneWorld(const tao_core_params_t &params) : p(params) {
  tao_kin_chain_init(&chain, p.arm, p.tool);
  std::memcpy(q, kHome, sizeof(q));
}

static void Mat(const double R[9], const double v[3], double o[3]) {
  for (int i = 0; i < 3; ++i) o[i] = R[3 * i] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2];
}
static void MatT(const double R[9], const double v[3], double o[3]) {
  for (int i = 0; i < 3; ++i) o[i] = R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2];
}
static void Cross(const double a[3], const double b[3], double o[3]) {
  o[0] = a[1] * b[2] - a[2] * b[1];
  o[1] = a[2] * b[0] - a[0] * b[2];
  o[2] = a[0] * b[1] - a[1] * b[0];
}

void PlaneWorld::Input(tao_core_input_t *in, const tao_core_chunk_t *chunk, uint32_t commands) {
  std::memset(in, 0, sizeof(*in));
  in->cycle = cycle;
  in->t_us = t_us;
  in->joints.num_joints = kNJ;
  std::memcpy(in->joints.q, q, sizeof(q));
  in->feedback_fresh = 1;
  in->commands = commands;
  in->chunk = chunk;
  tao_pose_t Ts, Tc;
  tao_kin_fk(&chain, q, TAO_FRAME_SENSOR, &Ts);
  tao_kin_fk(&chain, q, p.ctrl_frame, &Tc);
  std::memcpy(p_tcp, Tc.p, sizeof(p_tcp));
  const double depth = plane_z - Tc.p[2];
  f_env[0] = f_env[1] = 0.0;
  f_env[2] = depth > 0.0 ? k_env * depth : 0.0;
  // in base axes: weight at the CoM, the plane's force at the controller point; then into sensor axes
  double weight[3], r_com[3], tau[3], tmp[3], r_c[3], f[3];
  for (int i = 0; i < 3; ++i) weight[i] = p.ftcomp.tool_mass * p.ftcomp.gravity_base[i];
  Mat(Ts.R, p.ftcomp.tool_com_sensor, r_com);
  Cross(r_com, weight, tau);
  for (int i = 0; i < 3; ++i) r_c[i] = Tc.p[i] - Ts.p[i];
  Cross(r_c, f_env, tmp);
  for (int i = 0; i < 3; ++i) {
    tau[i] += tmp[i];
    f[i] = weight[i] + f_env[i];
  }
  MatT(Ts.R, f, in->wrench_raw);
  MatT(Ts.R, tau, in->wrench_raw + 3);
  for (int i = 0; i < 6; ++i) in->wrench_raw[i] += bias[i];
}

void PlaneWorld::Apply(const tao_core_output_t &out) {
  if (out.mode != TAO_MODE_INIT) std::memcpy(q, out.q_cmd, sizeof(q));
  ++cycle;
  t_us += kDtUs;
}

tao_core_chunk_t HoldChunk(int64_t seq, int64_t t_obs_us, const double q[kNJ], const double wrench_d[6], double p_c) {
  tao_core_chunk_t c;
  std::memset(&c, 0, sizeof(c));
  c.seq = seq;
  c.t_obs_us = t_obs_us;
  c.obs_cycle = t_obs_us / kDtUs;
  c.frame_period_us = 33333;
  c.num_frames = 30;
  c.num_joints = kNJ;
  c.p_contact = p_c;
  for (int k = 0; k < c.num_frames; ++k) {
    std::memcpy(c.q_target[k], q, sizeof(double) * kNJ);
    std::memcpy(c.wrench_d[k], wrench_d, sizeof(double) * 6);
  }
  return c;
}

uint64_t Fnv1a(const void *data, size_t n, uint64_t h) {
  const unsigned char *b = static_cast<const unsigned char *>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= b[i];
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace taotest
