// The walk generated from the URDF (tao_kin_walk.h) against the generic walk and against an independent
// reference: a chain from tao_kin_chain_init takes the generated walk, an edited one the generic walk; both must
// give the same bits, and an edit of any entry (the exact zeros and ones the generated walk leaves out included)
// must be honoured.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>

#include "kin_test_util.h"

using namespace kt;

namespace {

// Configurations within the limits, beyond them, and the special values where exact zeros appear in R.
std::vector<Vec7> configurations(const tao_kin_chain_t &c, int n_random) {
  std::mt19937_64 rng(31);
  std::vector<Vec7> qs;
  for (int n = 0; n < n_random; ++n) qs.push_back(random_q(c, rng));
  std::uniform_real_distribution<double> wide(-10.0, 10.0);
  for (int n = 0; n < n_random / 4; ++n) {
    Vec7 q;
    for (int j = 0; j < TAO_KIN_NJ; ++j) q(j) = wide(rng);
    qs.push_back(q);
  }
  for (int k = -4; k <= 4; ++k) qs.push_back(Vec7::Constant(k * std::acos(-1.0) / 2));
  return qs;
}

// A -0.0 where the URDF has +0.0 changes no product's value, but it is not the exact +0.0 the generated walk
// relies on, so this copy of the chain takes the generic walk.
tao_kin_chain_t generic_copy(const tao_kin_chain_t &c) {
  tao_kin_chain_t g = c;
  EXPECT_EQ(g.joint[0].origin.p[0], 0.0);
  g.joint[0].origin.p[0] = -0.0;
  return g;
}

// Independent reference: Eigen transforms, angle-axis joints, the geometric Jacobian from its definition.
struct Ref {
  Eigen::Isometry3d T;
  Eigen::Matrix<double, 6, 7> J;
};
Eigen::Isometry3d iso(const tao_pose_t &P) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_of(P);
  T.translation() = p_of(P);
  return T;
}
Ref reference(const tao_kin_chain_t &c, const Vec7 &q, tao_frame_t frame) {
  Eigen::Isometry3d T = iso(c.T_base_armbase);
  Vec3 z[TAO_KIN_NJ], o[TAO_KIN_NJ];
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    T = T * iso(c.joint[j].origin);
    const Vec3 a(c.joint[j].axis[0], c.joint[j].axis[1], c.joint[j].axis[2]);
    z[j] = T.linear() * a;
    o[j] = T.translation();
    T = T * Eigen::AngleAxisd(q(j), a);
  }
  if (frame != TAO_FRAME_FLANGE) T = T * iso(c.T_flange_sensor);
  if (frame == TAO_FRAME_TOOL) T = T * iso(c.T_sensor_tool);
  Ref r{T, {}};
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    r.J.block<3, 1>(0, j) = z[j].cross(T.translation() - o[j]);
    r.J.block<3, 1>(3, j) = z[j];
  }
  return r;
}

TEST(KinWalk, GeneratedWalkGivesTheGenericWalksBits) {
  for (tao_arm_t a : kArms)
    for (tao_tool_t t : kTools) {
      const tao_kin_chain_t c = chain(a, t), g = generic_copy(c);
      for (const Vec7 &q : configurations(c, 400))
        for (tao_frame_t f : kFrames) {
          tao_pose_t Tc, Tg;
          double Jc[42], Jg[42];
          ASSERT_EQ(tao_kin_jacobian(&c, q.data(), f, Jc, &Tc), TAO_KIN_OK);
          ASSERT_EQ(tao_kin_jacobian(&g, q.data(), f, Jg, &Tg), TAO_KIN_OK);
          ASSERT_EQ(0, std::memcmp(&Tc, &Tg, sizeof Tc)) << a << " " << t << " " << f << " q " << q.transpose();
          ASSERT_EQ(0, std::memcmp(Jc, Jg, sizeof Jc)) << a << " " << t << " " << f << " q " << q.transpose();
          ASSERT_EQ(tao_kin_fk(&c, q.data(), f, &Tg), TAO_KIN_OK);
          ASSERT_EQ(0, std::memcmp(&Tc, &Tg, sizeof Tc)) << "FK alone = FK of the Jacobian call";
        }
    }
}

// Both walks against the reference, on the URDF's chain and on edits of each kind of entry: a number the walk
// reads (an origin offset), an exact 0 it leaves out (made non-zero), an exact 1 it does not multiply by
// (the sensor mount turned), a +z axis (made x), a tool offset off the axis. Different operation order: a few
// ulp of 1 m; 1e-12 is the bound the Pinocchio comparison uses.
TEST(KinWalk, EveryEditOfTheChainIsHonoured) {
  const double kTol = 1e-12;
  auto edits = [](tao_kin_chain_t c, int kind) {
    switch (kind) {
      case 1: c.joint[2].origin.p[1] -= 0.02; break;
      case 2: c.joint[4].origin.p[0] = 0.013; break;
      case 3: {
        const Mat3 R = Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()).toRotationMatrix();
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c.T_flange_sensor.R) = R;
        break;
      }
      case 4: c.joint[3].axis[0] = 1.0, c.joint[3].axis[2] = 0.0; break;
      case 5: c.T_sensor_tool.p[0] = 0.04; break;
      default: break;
    }
    return c;
  };
  for (tao_arm_t a : kArms)
    for (tao_tool_t t : kTools)
      for (int kind = 0; kind <= 5; ++kind) {
        const tao_kin_chain_t c = edits(chain(a, t), kind);
        for (const Vec7 &q : configurations(c, 40))
          for (tao_frame_t f : kFrames) {
            const Ref r = reference(c, q, f);
            tao_pose_t T;
            Jac J;
            ASSERT_EQ(tao_kin_jacobian(&c, q.data(), f, J.data(), &T), TAO_KIN_OK);
            EXPECT_LT((R_of(T) - r.T.linear()).cwiseAbs().maxCoeff(), kTol) << "edit " << kind;
            EXPECT_LT((p_of(T) - r.T.translation()).cwiseAbs().maxCoeff(), kTol) << "edit " << kind;
            EXPECT_LT((J - r.J).cwiseAbs().maxCoeff(), kTol) << "edit " << kind;
          }
      }
}

}  // namespace
