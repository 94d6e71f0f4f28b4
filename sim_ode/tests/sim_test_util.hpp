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

// The pump task's scene as written (tasks/pump.toml, nominal) without the arm, and a free 10 g pusher resting on
// the head; push(k) [N, down] per period k. Events are collected.
struct PumpBench {
  Sim s;
  std::vector<Event> events;
  int pump = -1, pusher = -1;  // object indices
  explicit PumpBench(double duration_s = 10.0) {
    SceneSpec sc = load("tasks/pump.toml");
    sc.has_robot = false;
    sc.end_on_outcome = false;
    sc.duration_s = duration_s;
    for (size_t i = 0; i < sc.objects.size(); ++i)
      if (sc.objects[i].kind == ObjectKind::kPump) pump = static_cast<int>(i);
    const ObjectSpec& p = sc.objects[static_cast<size_t>(pump)];
    const Eigen::Vector3d top = p.pose * Eigen::Vector3d(0, 0, 0.5 * p.size.z() + p.pump.head_size.z());
    pusher = static_cast<int>(sc.objects.size());
    sc.objects.push_back(free_box("pusher", Eigen::Vector3d(0.04, 0.04, 0.01), 0.01, "steel", top + Eigen::Vector3d(0, 0, 0.005)));
    std::string err;
    EXPECT_TRUE(s.init(sc, 1, &err)) << err;
  }
  template <class Push>
  void run(int periods, Push push) {
    for (int k = 0; k < periods && !s.done(); ++k) {
      s.set_external_force(pusher, Eigen::Vector3d(0, 0, -push(k)));
      s.step(nullptr, false);
      for (const auto& e : s.take_events()) events.push_back(e);
    }
  }
  int count(Event::Kind kind) const {
    int n = 0;
    for (const auto& e : events) n += e.kind == kind;
    return n;
  }
  double travel() const { return s.objects()[static_cast<size_t>(pump)].pump_travel; }
};

}  // namespace tao::sim::test
