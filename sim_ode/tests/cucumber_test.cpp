// Peeling and Cutting Cucumber (src/tasks/peel.hpp, cut.hpp): the strip's force band and the flesh's force element,
// with the arm in position control (no firmware): the tool held at q0 with the cucumber moved under it, so that
// the blade presses into the skin (peel) or the edge stands in the flesh (cut) by a chosen depth.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "../src/tasks/cut.hpp"
#include "../src/tasks/peel.hpp"
#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {
namespace {

using test::hold_at;
using test::load;
using test::shift;

// Scene `file` (nominal) with the cucumber's top `depth` [m] above the tool centre at q0 (the blade in the skin by
// that much), the table and the board out of the way; `place` moves the cucumber on (along its axis, world).
struct CucumberRig {
  Sim s;
  std::vector<double> q0;
  Eigen::Vector3d axis;  // the cucumber's, world
  std::string tcp;
  CucumberRig(const char* file, const char* tcp_link, double depth, double along = 0.0) : tcp(tcp_link) {
    SceneSpec sc = load(file);
    std::string err;
    Sim probe;
    EXPECT_TRUE(probe.init(sc, 0, &err)) << err;
    q0 = sc.robot.q0;
    const Pose T = probe.model().fk(q0)[static_cast<size_t>(probe.model().link_index(tcp))];
    for (auto& o : sc.objects) {
      if (o.name == "cucumber") {
        axis = o.pose.linear().col(2);
        o.pose.translation() = T.translation() + along * axis;
        o.pose.translation().z() += depth - o.size.x();
      } else {
        o.pose.translation().z() -= 0.2;
      }
    }
    sc.duration_s = 30.0;
    sc.end_on_outcome = false;
    EXPECT_TRUE(s.init(sc, 1, &err)) << err;
  }
  // Hold q0 moved by `offset` (world) for n periods.
  void hold(int n, const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
    const Command c = hold_at(shift(s.model(), q0, offset, tcp));
    for (int k = 0; k < n && !s.done(); ++k) s.step(&c, false);
  }
  // Slide along the cucumber's axis from `from` to `to` [m, from q0's place] at v [m/s] (linear in the joints
  // between exact poses every 5 mm).
  void slide(double from, double to, double v) {
    const double step = to > from ? 0.005 : -0.005;
    std::vector<double> qa = shift(s.model(), q0, from * axis, tcp);
    for (double x = from; (to - x) * step > 1e-9;) {
      const double x1 = std::fabs(to - x) < std::fabs(step) ? to : x + step;
      const std::vector<double> qb = shift(s.model(), q0, x1 * axis, tcp);
      const int n = static_cast<int>(std::lround(std::fabs(x1 - x) / v / 1e-3));
      for (int k = 1; k <= n; ++k) {
        Command c = hold_at(qa);
        for (size_t j = 0; j < qa.size(); ++j) c.q_cmd[j] = qa[j] + (qb[j] - qa[j]) * k / n;
        s.step(&c, false);
      }
      qa = qb;
      x = x1;
    }
  }
};

const PeelTask& peel(const Sim& s) { return *dynamic_cast<const PeelTask*>(s.task()); }
const CutTask& cut(const Sim& s) { return *dynamic_cast<const CutTask*>(s.task()); }

TEST(Peel, AStripComesOffOnlyInsideTheForceBand) {
  // Skin 6 kN/m in series with steel: 0.8 mm in -> ~5 N (inside [2, 9] N), 3 mm -> ~18 N, 0.2 mm -> ~1 N.
  struct Case {
    double depth, f_lo, f_hi;
    bool strip;
  } cases[] = {{0.0008, 2.0, 9.0, true}, {0.003, 9.0, 30.0, false}, {0.0002, 0.0, 2.0, false}};
  for (const Case& c : cases) {
    CucumberRig rig("tasks/peel.toml", "right_peeler_tcp_link", c.depth, 0.06);  // the blade at s = -60 mm
    rig.hold(300);
    const double f_still = peel(rig.s).normal_force();
    EXPECT_GT(f_still, c.f_lo) << c.depth;
    EXPECT_LT(f_still, c.f_hi) << c.depth;
    EXPECT_EQ(peel(rig.s).longest(), 0.0) << "no strip without sliding along the axis";
    rig.slide(0.0, 0.12, 0.05);
    if (c.strip) {
      // 120 mm slid; the strip is the interval the contact point swept while peeling, less the slow ends.
      EXPECT_GT(peel(rig.s).longest(), 0.10) << c.depth;
      EXPECT_LT(peel(rig.s).longest(), 0.121) << c.depth;
      EXPECT_GT(peel(rig.s).path_band(), 0.10);
    } else {
      EXPECT_EQ(peel(rig.s).longest(), 0.0) << c.depth;
    }
  }
}

TEST(Peel, TheTextureShowsTheStripOnTheSkin) {
  CucumberRig rig("tasks/peel.toml", "right_peeler_tcp_link", 0.0008, 0.06);
  rig.hold(300);
  rig.slide(0.0, 0.12, 0.05);
  std::vector<ObjectAppearance> looks;
  rig.s.task()->appearance(&looks);
  ASSERT_EQ(looks.size(), 1u);
  const ObjectAppearance& a = looks[0];
  EXPECT_EQ(a.surface, ObjectAppearance::Surface::kSide);
  ASSERT_EQ(a.rgb.size(), static_cast<size_t>(3 * a.width * a.height));
  const PeelParams& p = peel(rig.s).params();
  int flesh = 0;
  for (size_t i = 0; i < a.rgb.size(); i += 3) flesh += a.rgb[i + 1] == static_cast<uint8_t>(p.flesh_rgb[1]);
  // A 16 mm strip of ~110 mm on a 40 x 200 mm cucumber's side: ~7 % of the texels.
  const double fraction = static_cast<double>(flesh) / (a.width * a.height);
  EXPECT_GT(fraction, 0.03);
  EXPECT_LT(fraction, 0.12);
}

TEST(Cut, APushedEdgeMeetsThePushResistanceAcrossItsChordAndTheSensorReadsIt) {
  const double depth = 0.005;
  CucumberRig far("tasks/cut.toml", "right_knife_tcp_link", -0.05);  // the cucumber 5 cm below the edge
  far.hold(400);
  CucumberRig rig("tasks/cut.toml", "right_knife_tcp_link", depth);
  rig.hold(400);
  const CutTask& t = cut(rig.s);
  ASSERT_EQ(t.kerfs().size(), 1u);
  const double r = t.cucumber().radius;
  auto chord = [&](double d) { return 2.0 * std::sqrt(r * r - (r - d) * (r - d)); };  // at depth d under the top
  // Still: the flesh yields where it cannot hold the edge (indented by more than rho / k' = 3.3 mm) and holds it
  // there with rho_push per metre of edge; nearer the chord's ends it holds it elastically with less. So the
  // force lies between rho_push over the yielded chord and rho_push over the whole chord in the flesh.
  const double yield_depth = t.resistance(0.0) / t.params().flesh_stiffness;
  EXPECT_GT(t.normal_force(), t.resistance(0.0) * chord(depth - yield_depth));
  EXPECT_LT(t.normal_force(), t.resistance(0.0) * chord(depth));
  EXPECT_NEAR(t.slicing_speed(), 0.0, 1e-3);
  // The element loads the wrist sensor as a contact would: the reading's change is the flesh's force.
  Eigen::Vector3d d;
  for (int k = 0; k < 3; ++k) d[k] = rig.s.wrench_true()[static_cast<size_t>(k)] - far.s.wrench_true()[static_cast<size_t>(k)];
  EXPECT_NEAR(d.norm(), t.force().norm(), 0.03 * t.force().norm());
  EXPECT_TRUE(t.contact());
}

TEST(Cut, SlicingLowersTheResistanceAndTheEdgeOnTheBoardCutsThrough) {
  SceneSpec sc = load("tasks/cut.toml");
  CutTask t;
  std::string err;
  ASSERT_TRUE(t.configure(sc.task, &err)) << err;
  const CutParams& p = t.params();
  EXPECT_DOUBLE_EQ(t.resistance(0.0), p.push_resistance);
  EXPECT_NEAR(t.resistance(p.slice_speed), 0.5 * (p.push_resistance + p.slice_resistance), 1e-9);
  EXPECT_LT(t.resistance(0.2), 0.3 * t.resistance(0.0));  // sawing at 20 cm/s: under a third of a push
  // Through: the edge held under the cucumber's bottom (the board is away here) cuts every column.
  CucumberRig rig("tasks/cut.toml", "right_knife_tcp_link", 0.0);
  for (int k = 0; k <= 45; ++k) rig.hold(40, Eigen::Vector3d(0, 0, -0.001 * k));
  EXPECT_EQ(rig.s.task()->outcome().status, TaskOutcome::Status::kSuccess) << rig.s.task()->outcome().reason;
  EXPECT_EQ(rig.s.task()->outcome().code, "cut_through");
  EXPECT_DOUBLE_EQ(cut(rig.s).kerfs()[0].area, 1.0);
}

}  // namespace
}  // namespace tao::sim
