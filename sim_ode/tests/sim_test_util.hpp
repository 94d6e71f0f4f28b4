// Helpers the emulator's gtests share: the shipped scenes, position commands, joint readback, free boxes.
#pragma once
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tao/sim/sim.hpp"

namespace tao::sim::test {

inline const std::string kScenes = TAO_SOURCE_DIR "/sim_ode/scenes/";

// A shipped scene (sim_ode/scenes/<name>); a load failure fails the calling test.
inline SceneSpec load(const std::string& name) {
  SceneSpec sc;
  std::string err;
  EXPECT_TRUE(load_scene(kScenes + name, &sc, &err)) << err;
  return sc;
}

// A position command to q [rad].
inline Command hold_at(const std::vector<double>& q) {
  Command c;
  c.mode = ServoMode::kPosition;
  c.q_cmd = q;
  return c;
}

// The measured joint positions [rad].
inline std::vector<double> joints(const Sim& s) {
  std::vector<double> q(static_cast<size_t>(s.num_joints()));
  for (int i = 0; i < s.num_joints(); ++i) q[static_cast<size_t>(i)] = s.q(i);
  return q;
}

// A free box of full lengths `size` [m] and mass [kg] whose centre starts at xyz [m] (world).
inline ObjectSpec free_box(const std::string& name, const Eigen::Vector3d& size, double mass,
                           const std::string& material, const Eigen::Vector3d& xyz) {
  ObjectSpec box;
  box.name = name;
  box.kind = ObjectKind::kBox;
  box.size = size;
  box.fixed = false;
  box.mass = mass;
  box.material = material;
  box.pose.translation() = xyz;
  return box;
}

}  // namespace tao::sim::test
