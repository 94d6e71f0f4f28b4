// Wiping Whiteboard Marks (src/tasks/wipe.hpp): the ink wear law and the outcome, with the arm in position
// control (no firmware): the eraser pressed into the board by a chosen depth, slid by joint commands.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>

#include "../src/tasks/wipe.hpp"
#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {
namespace {

using test::hold_at;
using test::load;

constexpr const char* kTcp = "right_eraser_tcp_link";

// q moved so that the tool centre moves by dp [m] and its orientation stays (least-norm steps on a numeric
// 6 x 7 Jacobian of position and rotation error).
std::vector<double> shift(const Model& m, std::vector<double> q, const Eigen::Vector3d& dp) {
  const int link = m.link_index(kTcp);
  const Pose T0 = m.fk(q)[static_cast<size_t>(link)];
  const Eigen::Vector3d goal = T0.translation() + dp;
  auto error = [&](const std::vector<double>& qq) {
    const Pose T = m.fk(qq)[static_cast<size_t>(link)];
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = goal - T.translation();
    const Eigen::AngleAxisd aa(T0.linear() * T.linear().transpose());
    e.tail<3>() = aa.angle() * aa.axis();
    return e;
  };
  for (int it = 0; it < 20; ++it) {
    const Eigen::Matrix<double, 6, 1> e = error(q);
    if (e.norm() < 1e-9) break;
    Eigen::Matrix<double, 6, 7> J;
    for (int j = 0; j < 7; ++j) {
      std::vector<double> qj = q;
      qj[static_cast<size_t>(j)] += 1e-7;
      J.col(j) = (e - error(qj)) / 1e-7;
    }
    const Eigen::Matrix<double, 7, 1> dq = J.transpose() * (J * J.transpose()).ldlt().solve(e);
    for (int j = 0; j < 7; ++j) q[static_cast<size_t>(j)] += dq[j];
  }
  return q;
}

// The wipe scene (nominal) with its board's top `depth` [m] above the pad's face at q0 (pressed in by that much
// when the arm holds q0) and one round mark of radius r [m] at the board's centre, under the pad.
struct WipeRig {
  Sim s;
  std::vector<double> q0;
  Eigen::Vector3d u;  // a horizontal direction along the pad's short side (the strokes'), world
  std::vector<Event> events;
  WipeRig(double depth, double r = 0.01, double duration_s = 30.0, double wear_work = 150.0) {
    SceneSpec sc = load("tasks/wipe.toml");
    std::string err;
    Sim probe;
    EXPECT_TRUE(probe.init(sc, 0, &err)) << err;
    q0 = sc.robot.q0;
    const Pose T = probe.model().fk(q0)[static_cast<size_t>(probe.model().link_index(kTcp))];
    u = T.linear().col(1);
    u.z() = 0;
    u.normalize();
    for (auto& o : sc.objects) {
      if (o.name == "board") {
        o.pose.translation() = Eigen::Vector3d(T.translation().x(), T.translation().y(), T.translation().z() + depth - 0.5 * o.size.z());
      } else if (o.name == "table") {
        o.pose.translation().z() -= 0.2;  // out of the way
      }
    }
    sc.task.params["marks"].values = {0, 0, 0, 0, 2 * r};  // a dot: a segment of zero length
    sc.task.params["wear_work"].values = {wear_work};
    sc.duration_s = duration_s;
    sc.end_on_outcome = false;
    EXPECT_TRUE(s.init(sc, 1, &err)) << err;
  }
  const WipeTask& task() const { return *dynamic_cast<const WipeTask*>(s.task()); }
  // Hold q0 (+ offset) for `settle` periods, then slide along u by +-amp [m] at hz for `periods`, the pad kept
  // level (the joints on the parabola through the exact poses at -amp, 0, +amp: a third-order error, microns).
  void slide(double amp, double hz, int periods, int settle = 500, const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
    const std::vector<double> base = shift(s.model(), q0, offset);
    const double a = std::max(amp, 1e-3);
    const std::vector<double> plus = shift(s.model(), base, a * u), minus = shift(s.model(), base, -a * u);
    Command c = hold_at(base);
    for (int k = 0; k < settle + periods && !s.done(); ++k) {
      const double x = k < settle ? 0.0 : amp * std::sin(2 * M_PI * hz * 1e-3 * (k - settle)) / a;
      for (size_t j = 0; j < base.size(); ++j)
        c.q_cmd[j] = base[j] + 0.5 * x * (plus[j] - minus[j]) + 0.5 * x * x * (plus[j] + minus[j] - 2 * base[j]);
      s.step(&c, false);
      for (const auto& e : s.take_events()) events.push_back(e);
    }
  }
  double removed() const { return 1.0 - task().ink_left(); }
};

TEST(Wipe, InkStartsOnTheMarksCellsOnlyAndTheTextureShowsIt) {
  WipeRig rig(0.003, 0.01);
  const WipeTask& t = rig.task();
  int marked = 0;
  for (size_t c = 0; c < t.ink().size(); ++c) {
    EXPECT_EQ(t.ink()[c], t.target()[c] ? 1.0 : 0.0);
    marked += t.target()[c];
  }
  // A 10 mm dot on 4 mm cells: the cells whose centres lie within it, about pi r^2 / cell^2 = 19.6.
  EXPECT_NEAR(marked, M_PI * 0.01 * 0.01 / (0.004 * 0.004), 6);
  std::vector<uint8_t> rgb;
  t.texture(&rgb);
  ASSERT_EQ(rgb.size(), 3u * t.ink().size());
  for (size_t c = 0; c < t.ink().size(); ++c) {
    EXPECT_EQ(rgb[3 * c + 2], t.target()[c] ? 200 : 240) << c;  // marker blue / the board's white
  }
  EXPECT_EQ(rig.s.objects()[static_cast<size_t>(t.board_index())].ink_left, 1.0);  // truth from cycle 0
  // The renderer's hook (CONTRACTS.md section 8): the same texture on the board's top face.
  std::vector<ObjectAppearance> looks;
  rig.s.task()->appearance(&looks);
  ASSERT_EQ(looks.size(), 1u);
  EXPECT_EQ(looks[0].object, t.board_index());
  EXPECT_EQ(looks[0].surface, ObjectAppearance::Surface::kTop);
  EXPECT_EQ(looks[0].width, t.nx());
  EXPECT_EQ(looks[0].height, t.ny());
  EXPECT_EQ(looks[0].rgb, rgb);
}

TEST(Wipe, NoWearWithoutSlidingOrBelowTheThresholdPressure) {
  WipeRig still(0.003);
  still.slide(0.0, 1.0, 2000);
  EXPECT_TRUE(still.s.task()->contact());
  EXPECT_LT(still.removed(), 1e-6);  // 15 N, no sliding
  // 0.5 mm into the 5 kN/m felt: ~2.5 N over 7.5e-3 m^2 = 330 Pa < p_0 = 500 Pa: the felt glides over the ink.
  WipeRig light(0.0005);
  light.slide(0.02, 1.0, 3000);
  EXPECT_TRUE(light.s.task()->contact());
  EXPECT_LT(light.removed(), 1e-6);
  EXPECT_GT(light.task().path_contact(), 0.1);
  EXPECT_LT(light.task().mean_pressure(), 500.0);
}

TEST(Wipe, WearGrowsWithPressureAboveTheThresholdTimesTheSlidingDistance) {
  // Archard with a threshold: removed ink = (p - p_0) s / W. A dry ink (W large) so that no cell runs out.
  const double W = 1e5;
  WipeRig a(0.003, 0.01, 30.0, W), b(0.005, 0.01, 30.0, W), c(0.003, 0.01, 30.0, W);
  a.slide(0.01, 1.0, 2000);  // 2 cycles of +-1 cm: 8 cm
  b.slide(0.01, 1.0, 2000);
  c.slide(0.01, 1.0, 4000);  // twice the path
  ASSERT_GT(a.removed(), 0.0);
  // Twice the sliding distance at the same pressure: twice the wear (the dot stays under the 50 mm pad).
  EXPECT_NEAR(c.removed() / a.removed(), 2.0, 0.1);
  // Pressure: the ratio of (p - p_0), with p the measured mean pressure of each run.
  const double pa = a.task().mean_pressure(), pb = b.task().mean_pressure();
  EXPECT_NEAR(pa, 4975.0 * 0.003 / 7.5e-3, 0.1 * pa);  // felt and board in series, over the pad's area
  EXPECT_NEAR(b.removed() / a.removed(), (pb - 500.0) / (pa - 500.0), 0.1 * (pb - 500.0) / (pa - 500.0));
  // The amount: (p - p_0) x the pad's path / W, per unit of the dot's area (it stays inside the pad).
  EXPECT_NEAR(a.removed(), (pa - 500.0) * a.task().path_contact() / W, 0.1 * a.removed());
}

TEST(Wipe, SlidingPressedOverTheMarkWipesItAndSucceeds) {
  WipeRig rig(0.003);
  rig.slide(0.02, 1.0, 4000);
  const TaskOutcome& o = rig.s.task()->outcome();
  EXPECT_EQ(o.status, TaskOutcome::Status::kSuccess);
  EXPECT_EQ(o.code, "wiped");
  EXPECT_GE(o.value, 0.95);
  EXPECT_EQ(o.threshold, 0.95);
  EXPECT_FALSE(o.final);  // still on the board
  int successes = 0;
  for (const auto& e : rig.events) successes += e.kind == Event::kSuccess;
  EXPECT_EQ(successes, 1);
  EXPECT_TRUE(rig.s.task()->contact());
  const ObjectState& board = rig.s.objects()[static_cast<size_t>(rig.task().board_index())];
  EXPECT_LT(board.ink_left, 0.05);
  // What the cameras see: the wiped cells back to (nearly) the board's colour.
  std::vector<ObjectAppearance> looks;
  rig.s.task()->appearance(&looks);
  ASSERT_EQ(looks.size(), 1u);
  int blue = 0;
  for (size_t c = 0; c < rig.task().ink().size(); ++c) blue += looks[0].rgb[3 * c] < 200;
  EXPECT_LE(blue, 1);
  // Lifted off for more than release_s: the success is final.
  const std::vector<double> up = shift(rig.s.model(), rig.q0, Eigen::Vector3d(0, 0, 0.02));
  for (int k = 0; k < 1000; ++k) {
    const Command c = hold_at(up);
    rig.s.step(&c, false);
  }
  EXPECT_FALSE(rig.s.task()->contact());
  EXPECT_TRUE(rig.s.task()->outcome().final);
}

TEST(Wipe, TheFailureAtTheEndSaysWhyNoContactLostContactOrInsufficientPressure) {
  {
    WipeRig air(-0.01, 0.01, 3.0);  // the board 1 cm below the pad
    air.slide(0.02, 1.0, 3000);
    EXPECT_EQ(air.s.task()->outcome().code, "no_contact");
    EXPECT_EQ(air.s.task()->outcome().status, TaskOutcome::Status::kFailure);
    EXPECT_TRUE(air.s.task()->outcome().final);
  }
  {
    WipeRig light(0.0005, 0.01, 3.5);
    light.slide(0.02, 1.0, 3000);
    EXPECT_EQ(light.s.task()->outcome().code, "insufficient_pressure");
    EXPECT_NE(light.s.task()->outcome().reason.find("mean wiping pressure"), std::string::npos);
  }
  {
    // Wipes for half a stroke with a dry ink, then goes on 1.5 cm above the board: lost contact.
    WipeRig lifted(0.003, 0.01, 4.0, 2000.0);
    lifted.slide(0.02, 1.0, 250);
    lifted.slide(0.02, 1.0, 4000, 0, Eigen::Vector3d(0, 0, 0.015));  // to the 4 s limit
    EXPECT_GT(lifted.task().path_air(), 2.0 * lifted.task().path_contact());
    EXPECT_EQ(lifted.s.task()->outcome().code, "lost_contact");
  }
  {
    // Pressed and sliding, just not long enough for the dry ink: "incomplete" (neither pressure nor contact).
    WipeRig short_(0.003, 0.01, 2.0, 2000.0);
    short_.slide(0.02, 1.0, 1500);
    EXPECT_EQ(short_.s.task()->outcome().code, "incomplete");
  }
}

}  // namespace
}  // namespace tao::sim
