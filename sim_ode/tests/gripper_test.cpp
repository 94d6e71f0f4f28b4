// The G1 gripper in the emulator (gripper.hpp) and the blind_box task's outcome (src/tasks/blind_box.cpp): the
// finger drive (the URDF's rate and force limits), the grasp constraint, a held can's weight on the wrist F/T
// reading, and the criterion on cans put into bins. The blind_box scene, the arm held at q0 by position commands
// (no firmware, no bus).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {
namespace {

using test::hold_at;
using test::load;

constexpr double kG = 9.81;
constexpr double kCanH = 0.105;  // the scene's can height [m]

// The blind_box scene (nominal, fill = full or empty). between_fingers: the can hangs between the open fingers
// (opening0 = 75 mm), its top 35 mm above the grasp centre, as a grasp leaves it; else it stands on the table
// 15 cm from the gripper. The episode runs long and does not end on the outcome.
struct GripRig {
  Sim s;
  int can = -1;
  std::vector<double> q0;
  std::vector<Event> events;
  GripRig(bool between_fingers, bool full = true, double mass_full = 0.40) {
    SceneSpec sc = load("tasks/blind_box.toml");
    sc.task.params["fill"].values = {full ? 1.0 : 0.0};
    sc.task.params["mass_full"].values = {mass_full};
    sc.duration_s = 60.0;
    sc.end_on_outcome = false;
    sc.gripper.opening0 = between_fingers ? 0.075 : 0.0;
    std::string err;
    Sim probe;
    EXPECT_TRUE(probe.init(sc, 0, &err)) << err;
    const Pose T = probe.model().fk(sc.robot.q0)[static_cast<size_t>(probe.model().link_index("right_gripper_tcp_link"))];
    for (auto& o : sc.objects)
      if (o.name == "can") {
        if (between_fingers)
          o.pose.translation() = T.translation() + Eigen::Vector3d(0, 0, 0.035 - 0.5 * kCanH);
        else
          o.pose.translation().x() -= 0.15;
      }
    q0 = sc.robot.q0;
    EXPECT_TRUE(s.init(sc, 1, &err)) << err;
    can = s.object_index("can");
  }
  void run(double seconds) {
    const Command c = hold_at(q0);
    for (int k = 0; k < static_cast<int>(seconds * 1000.0 + 0.5); ++k) {
      s.step(&c, false);
      for (auto& e : s.take_events()) events.push_back(e);
    }
  }
  // The true F/T force over `seconds` (mean), rotated into the world [N].
  Eigen::Vector3d ft_force_world(double seconds) {
    const Pose T = s.model().link_pose(s.model().link_index("right_ft_sensor_link"));
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    const int n = static_cast<int>(seconds * 1000.0 + 0.5);
    const Command c = hold_at(q0);
    for (int k = 0; k < n; ++k) {
      s.step(&c, false);
      const Wrench& w = s.wrench_true();
      sum += Eigen::Vector3d(w[0], w[1], w[2]);
    }
    return T.linear() * sum / n;
  }
};

TEST(Gripper, TheFingersOpenAtTheUrdfVelocityLimitAndStopAtTheTarget) {
  GripRig r(false);
  ASSERT_TRUE(r.s.gripper().present());
  EXPECT_NEAR(r.s.gripper().opening(), 0.0, 1e-6);
  r.s.command_gripper(GripperMode::kPosition, 0.09);
  double last = r.s.gripper().opening(), rate_max = 0.0;
  for (int k = 0; k < 1000; ++k) {
    r.run(0.001);
    const double rate = (r.s.gripper().opening() - last) / 0.001;
    rate_max = std::max(rate_max, rate);
    last = r.s.gripper().opening();
  }
  // Two fingers at 0.1 m/s each (the URDF): 0.2 m/s opening rate; the position loop ends it at the target.
  EXPECT_LE(rate_max, 0.2 * 1.02);
  EXPECT_GE(rate_max, 0.2 * 0.9);
  EXPECT_NEAR(r.s.gripper().opening(), 0.09, 2e-4);
  EXPECT_LT(std::fabs(r.s.gripper().force()), 1.0);  // nothing between the fingers: the drive barely works
  EXPECT_FALSE(r.s.gripper().object_detected());
  EXPECT_EQ(r.s.gripper().grasped(), -1);
}

TEST(Gripper, ClosingOnACanSqueezesAtTheForceLimitAndTheGraspHoldsIt) {
  GripRig r(true);
  const double z0 = r.s.objects()[static_cast<size_t>(r.can)].pose.translation().z();
  r.s.command_gripper(GripperMode::kPosition, 0.0);
  r.run(1.0);
  const ObjectState& can = r.s.objects()[static_cast<size_t>(r.can)];
  EXPECT_EQ(r.s.gripper().grasped(), r.can);
  EXPECT_TRUE(can.grasped);
  // The fingers stop on the 66 mm can (each pad ~1 mm into it at 20 N / 2e4 N/m) and push with 20 N each.
  EXPECT_NEAR(r.s.gripper().opening(), 0.066, 2.5e-3);
  EXPECT_NEAR(r.s.gripper().force(), 20.0, 1.0);
  EXPECT_TRUE(r.s.gripper().object_detected());
  // Caught where it fell to: free fall for the ~45 ms the pads take to close the 9 mm gap (at 0.2 m/s): ~10 mm.
  EXPECT_NEAR(can.pose.translation().z(), z0 - 0.5 * kG * 0.045 * 0.045, 0.003);
  EXPECT_LT(can.v.norm(), 1e-3);
}

// The only cue of the task: a held can's weight reaches the wrist sensor through the physics (grasp constraint
// and finger contacts on the tool side of the F/T joint). Compared with the same gripper closed on nothing.
class GraspedWeight : public ::testing::TestWithParam<bool> {};

TEST_P(GraspedWeight, IsOnTheWristForceWithinTwoPercent) {
  const bool full = GetParam();
  GripRig empty_hand(false), held(true, full);
  for (GripRig* r : {&empty_hand, &held}) {
    r->s.command_gripper(GripperMode::kPosition, 0.0);
    r->run(1.5);
  }
  ASSERT_EQ(held.s.gripper().grasped(), held.can);
  const Eigen::Vector3d d = held.ft_force_world(0.2) - empty_hand.ft_force_world(0.2);
  const double m = full ? 0.40 : 0.05;
  // The sensor reads what the tool side applies to link 7: the can's weight, straight down.
  EXPECT_NEAR(d.z(), -m * kG, 0.02 * m * kG + 0.01) << d.transpose();
  EXPECT_LT(d.head<2>().norm(), 0.02 * m * kG + 0.01) << d.transpose();
}

INSTANTIATE_TEST_SUITE_P(FullAndEmpty, GraspedWeight, ::testing::Bool());

TEST(Gripper, OpeningReleasesTheCanAndTheWristForceReturns) {
  GripRig empty_hand(false), r(true);
  r.s.command_gripper(GripperMode::kPosition, 0.0);
  empty_hand.s.command_gripper(GripperMode::kPosition, 0.09);
  r.run(1.0);
  ASSERT_EQ(r.s.gripper().grasped(), r.can);
  r.s.command_gripper(GripperMode::kPosition, 0.09);
  r.run(0.1);
  EXPECT_EQ(r.s.gripper().grasped(), -1) << "released while the fingers open";
  r.run(1.5);
  empty_hand.run(2.6);
  const ObjectState& can = r.s.objects()[static_cast<size_t>(r.can)];
  EXPECT_NEAR(can.pose.translation().z(), 0.16 + 0.5 * kCanH, 2e-3) << "fell onto the table and stands there";
  const Eigen::Vector3d d = r.ft_force_world(0.2) - empty_hand.ft_force_world(0.2);
  EXPECT_LT(d.norm(), 0.02) << d.transpose();
}

TEST(Gripper, AFaultHoldsTheOpening) {
  GripRig r(true);
  r.s.command_gripper(GripperMode::kPosition, 0.0);
  r.run(1.0);
  ASSERT_EQ(r.s.gripper().grasped(), r.can);
  r.s.raise_fault(1u);
  r.s.command_gripper(GripperMode::kPosition, 0.09);  // ignored while the fault holds the gripper
  r.run(0.5);
  EXPECT_EQ(r.s.gripper().grasped(), r.can) << "a held object stays held";
  EXPECT_NEAR(r.s.gripper().opening(), 0.066, 2.5e-3);
}

// The criterion without the arm: a can set down (from 1 cm) into a bin, or onto the table.
struct BinRig {
  Sim s;
  std::vector<Event> events;
  BinRig(bool full, const char* where) {
    SceneSpec sc = load("tasks/blind_box.toml");
    sc.has_robot = false;
    sc.task.params["fill"].values = {full ? 1.0 : 0.0};
    sc.duration_s = 2.0;
    Eigen::Vector3d at = Eigen::Vector3d::Zero();
    for (const auto& o : sc.objects)
      if (o.name == where) at = o.pose.translation() + Eigen::Vector3d(0, 0, 0.5 * o.size.z());
    for (auto& o : sc.objects)
      if (o.name == "can") o.pose.translation() = at + Eigen::Vector3d(0.0, 0.0, 0.5 * kCanH + 0.01);
    std::string err;
    EXPECT_TRUE(s.init(sc, 1, &err)) << err;
    while (!s.done()) {
      s.step(nullptr, false);
      for (auto& e : s.take_events()) events.push_back(e);
    }
  }
  const TaskOutcome& outcome() const { return s.task()->outcome(); }
};

TEST(BlindBox, ACanRestingInTheBinForItsMassIsSorted) {
  for (bool full : {true, false}) {
    BinRig r(full, full ? "bin_full" : "bin_empty");
    EXPECT_EQ(r.outcome().status, TaskOutcome::Status::kSuccess) << r.outcome().reason;
    EXPECT_EQ(r.outcome().code, "sorted");
    EXPECT_EQ(r.outcome().value, 1.0);
    const ObjectState& can = r.s.objects()[static_cast<size_t>(r.s.object_index("can"))];
    EXPECT_EQ(can.in_bin, r.s.object_index(full ? "bin_full" : "bin_empty"));
    EXPECT_EQ(can.can_full, full ? 1 : 0);
    EXPECT_NEAR(can.mass, full ? 0.40 : 0.05, 1e-12);
  }
}

TEST(BlindBox, ACanInTheOtherBinIsTheWrongBin) {
  for (bool full : {true, false}) {
    BinRig r(full, full ? "bin_empty" : "bin_full");
    EXPECT_EQ(r.outcome().status, TaskOutcome::Status::kFailure);
    EXPECT_EQ(r.outcome().code, "wrong_bin") << r.outcome().reason;
  }
}

TEST(BlindBox, ACanLeftOnTheTableIsNotSorted) {
  BinRig r(true, "table");
  EXPECT_EQ(r.outcome().status, TaskOutcome::Status::kFailure);
  EXPECT_EQ(r.outcome().code, "not_sorted") << r.outcome().reason;
  EXPECT_EQ(r.outcome().value, 0.0);
}

}  // namespace
}  // namespace tao::sim
