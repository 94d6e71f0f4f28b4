// Physics of the emulator: free fall, servo hold, F/T weight wrench, compliant contact, pump.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {
namespace {

constexpr double kG = 9.81;  // [m/s^2], the scenes' gravity
using test::hold_at;
using test::joints;
using test::load;

TEST(Physics, AFreeBodyFallsAsGravityPredicts) {
  SceneSpec sc;
  sc.has_robot = false;
  ObjectSpec ball;
  ball.name = "ball";
  ball.kind = ObjectKind::kSphere;
  ball.size.x() = 0.05;
  ball.fixed = false;
  ball.mass = 0.3;
  ball.pose.translation() = Eigen::Vector3d(0, 0, 10.0);
  sc.objects.push_back(ball);
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  const double h = sc.dt_control;
  constexpr int kSteps = 500;
  for (int n = 1; n <= kSteps; ++n) {
    s.step(nullptr, false);
    const double z = s.objects()[0].pose.translation().z();
    // ODE integrates semi-implicit Euler: v_n = -g h n, z_n = z_0 - g h^2 n (n + 1) / 2, exact up to rounding.
    const double z_discrete = 10.0 - kG * h * h * n * (n + 1) / 2.0;
    ASSERT_NEAR(z, z_discrete, 1e-9) << "step " << n;
    // Against the continuous parabola the scheme is off by g h t / 2 (first order in h).
    const double t = n * h;
    ASSERT_NEAR(z, 10.0 - 0.5 * kG * t * t, 0.5 * kG * h * t + 1e-12);
  }
  EXPECT_NEAR(s.objects()[0].v.z(), -kG * kSteps * h, 1e-9);
}

TEST(Physics, TheArmHeldByItsServosUnderGravityStaysWithinATenthOfAMilliradian) {
  SceneSpec sc = load("table.toml");
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  const std::vector<double> q0 = sc.robot.q0;
  const Command c = hold_at(q0);
  double worst = 0;
  for (int k = 0; k < 2000; ++k) {
    s.step(&c, false);
    for (int i = 0; i < s.num_joints(); ++i) worst = std::max(worst, std::fabs(s.q(i) - q0[static_cast<size_t>(i)]));
  }
  // The velocity servo (ODE motor) absorbs gravity within one step; what remains is the joint constraint's
  // softness (CFM 1e-9) and the first steps' sag before the motor force builds up: 1e-4 rad = 0.06 mm at the TCP.
  EXPECT_LT(worst, 1e-4);
  EXPECT_EQ(s.faults(), 0u);
  // The shoulder must really carry the arm: a real torque against gravity, within the effort limit.
  EXPECT_GT(std::fabs(s.tau(1)), 1.0);
  EXPECT_LT(std::fabs(s.tau(1)), s.model().joint_def(1).effort);
}

class PhysicsFt : public ::testing::TestWithParam<FtModel> {};

TEST_P(PhysicsFt, ForFiftyRandomStaticPosesTheSensorReadsTheToolWeightInTheSensorFrame) {
  SceneSpec sc = load("table.toml");
  sc.objects.clear();  // free space: nothing touches the tool
  sc.ft = FtSensorParams{};  // noise off
  sc.robot.ft_model = GetParam();
  Rng pick(42);
  double worst_f = 0, worst_t = 0;
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<double> q(7);
    Sim probe;  // joint limits from the URDF
    std::string err;
    ASSERT_TRUE(probe.init(sc, 1, &err)) << err;
    for (int i = 0; i < 7; ++i) {
      const auto& jd = probe.model().joint_def(i);
      q[static_cast<size_t>(i)] = pick.uniform(0.8 * jd.lower, 0.8 * jd.upper);
    }
    SceneSpec sp = sc;
    sp.robot.q0 = q;
    Sim s;
    ASSERT_TRUE(s.init(sp, 1, &err)) << err;
    const Command c = hold_at(q);
    for (int k = 0; k < 200; ++k) s.step(&c, false);  // 0.2 s: kp = 60/s transients decay to e^-12
    double qd_max = 0;
    for (int i = 0; i < 7; ++i) qd_max = std::max(qd_max, std::fabs(s.qd(i)));
    ASSERT_LT(qd_max, 1e-4) << "pose " << trial << " has not settled";
    // Expected: the carried inertial (mount plate + tool) under gravity, through the sensor orientation of the
    // URDF's forward kinematics at the measured q (not ODE's body poses).
    const Model& m = s.model();
    const Inertial tool = m.tool_inertial();
    const Pose T_w_s = m.fk(joints(s))[static_cast<size_t>(m.ft_sensor_link())];
    const Eigen::Vector3d f_s = T_w_s.linear().transpose() * (tool.mass * Eigen::Vector3d(0, 0, -kG));
    const Eigen::Vector3d t_s = tool.com.cross(f_s);
    const Wrench& w = s.wrench_true();
    const Wrench& y = s.wrench_sensor();
    for (int i = 0; i < 3; ++i) {
      worst_f = std::max(worst_f, std::fabs(w[static_cast<size_t>(i)] - f_s[i]));
      worst_t = std::max(worst_t, std::fabs(w[static_cast<size_t>(3 + i)] - t_s[i]));
      EXPECT_EQ(w[static_cast<size_t>(i)], y[static_cast<size_t>(i)]);  // noise off: reading = truth
    }
  }
  // Settled (|qd| < 1e-4 rad/s) the tool's acceleration is below ~1e-3 m/s^2, so m a < 0.3 mN; the pose error
  // of the soft joint constraints is ~1e-7 rad, i.e. 2.5 N x 1e-7 in force. 2 mN and 0.2 mN m (CoM arm 5 cm)
  // are an order of magnitude above both and 1/1000 of the 2.55 N weight.
  EXPECT_LT(worst_f, 2e-3);
  EXPECT_LT(worst_t, 2e-4);
  std::printf("F/T weight wrench (%s): worst force error %.3g N, torque error %.3g N m\n",
              GetParam() == FtModel::kNewtonEuler ? "Newton-Euler" : "joint feedback", worst_f, worst_t);
}

INSTANTIATE_TEST_SUITE_P(BothModels, PhysicsFt, ::testing::Values(FtModel::kNewtonEuler, FtModel::kJointFeedback),
                         [](const auto& info) {
                           return std::string(info.param == FtModel::kNewtonEuler ? "NewtonEuler" : "JointFeedback");
                         });

// Rest a free probe of mass m on a compliant pad: it sinks F/k with F = m g.
double sink_depth(const ObjectSpec& probe, double* k_expected) {
  SceneSpec sc = load("compliant_surface.toml");
  sc.has_robot = false;
  sc.objects.push_back(probe);
  Sim s;
  std::string err;
  EXPECT_TRUE(s.init(sc, 1, &err)) << err;
  for (int k = 0; k < 3000; ++k) s.step(nullptr, false);
  double kk, c, mu;
  MaterialTable t;
  for (const auto& m : sc.materials) t.add(m);
  t.add(Material{"steel", 1e7, 1e4, 0.4});
  t.pair(t.find("foam"), t.find(probe.material), &kk, &c, &mu);
  *k_expected = kk;
  const double top = sc.objects[0].pose.translation().z() + 0.5 * sc.objects[0].size.z();
  const double bottom = s.objects()[1].pose.translation().z() -
                        (probe.kind == ObjectKind::kSphere ? probe.size.x() : 0.5 * probe.size.z());
  EXPECT_LT(s.objects()[1].v.norm(), 1e-5);  // at rest
  EXPECT_TRUE(s.objects()[0].in_contact);
  EXPECT_NEAR(s.objects()[0].force.z(), -probe.mass * kG, 1e-6 * probe.mass * kG);  // pad carries the weight
  return top - bottom;
}

TEST(Physics, PressingTheCompliantSurfaceWithForceFSinksFOverK) {
  for (const ObjectKind kind : {ObjectKind::kSphere, ObjectKind::kBox}) {
    ObjectSpec probe;
    probe.name = "probe";
    probe.kind = kind;
    probe.size = kind == ObjectKind::kSphere ? Eigen::Vector3d(0.02, 0, 0) : Eigen::Vector3d(0.05, 0.05, 0.02);
    probe.fixed = false;
    probe.mass = 1.5;
    probe.material = "steel";
    probe.pose.translation() = Eigen::Vector3d(0.5, -0.5, 0.505 + 0.03);
    double k;
    const double d = sink_depth(probe, &k);
    const double d_expected = probe.mass * kG / k;  // 7.4 mm
    // 5 % is the bound; ODE's spring is exact in statics, so this also catches a wrong ERP/CFM formula
    // or a contact count that is not shared (the box touches at 4 corners: 4x too stiff without sharing).
    EXPECT_NEAR(d, d_expected, 0.05 * d_expected) << (kind == ObjectKind::kSphere ? "sphere" : "box");
  }
}

TEST(Physics, TheToolsPatchContactPressesLikeTheMultiPointContact) {
  // The eraser held at q0 presses the pad ~5 mm (scene comment): force and moment at the sensor must not depend
  // on whether the 4 corner contacts are merged into one at the patch centroid.
  Wrench w[2];
  int points[2];
  for (int patch = 0; patch < 2; ++patch) {
    SceneSpec sc = load("compliant_surface.toml");
    sc.robot_contact_patch = patch == 1;
    Sim s;
    std::string err;
    ASSERT_TRUE(s.init(sc, 1, &err)) << err;
    const Command c = hold_at(sc.robot.q0);
    for (int k = 0; k < 1500; ++k) s.step(&c, false);
    w[patch] = s.wrench_true();
    points[patch] = s.contacts_last_step();
  }
  EXPECT_EQ(points[0], 4);  // box on box: four corners
  EXPECT_EQ(points[1], 1);
  EXPECT_LT(w[0][2], -5.0);  // pressing: ~10 N up against 2.55 N of tool weight
  // Same resultant: the patch has the summed stiffness at the depth-weighted centroid; 1 % of the force, and
  // 1 mN m of moment (1 % of 10 N at a 1 cm lever), cover the slightly different settled pose.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(w[1][static_cast<size_t>(i)], w[0][static_cast<size_t>(i)], 0.01 * std::fabs(w[0][2]));
    EXPECT_NEAR(w[1][static_cast<size_t>(3 + i)], w[0][static_cast<size_t>(3 + i)], 1e-3);
  }
}

// The eraser pressing the pad (~10 N) with a sinusoidal ripple on joint 1's command; returns the largest
// tangential force on the pad and the largest ratio of a friction row's force to the normal force.
void press_with_ripple(double amplitude, double hz, double* ft_max, double* row_ratio_max) {
  SceneSpec sc = load("compliant_surface.toml");
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  *ft_max = 0;
  *row_ratio_max = 0;
  for (int k = 0; k < 3000; ++k) {
    Command c = hold_at(sc.robot.q0);
    if (k >= 1000) c.q_cmd[0] += amplitude * std::sin(2 * M_PI * hz * 1e-3 * k);
    s.step(&c, false);
    if (k < 1500) continue;
    const Eigen::Vector3d f = s.objects()[0].force;
    if (-f.z() < 1.0) continue;
    *ft_max = std::max(*ft_max, std::hypot(f.x(), f.y()));
    *row_ratio_max = std::max(*row_ratio_max, std::max(std::fabs(f.x()), std::fabs(f.y())) / -f.z());
  }
}

TEST(Physics, AMicroradianCommandRippleOnTheSoftPadGivesAProportionalShearForceNotFullFriction) {
  // The foam shears (sim.cpp kShearRatio): 1e-5 rad at joint 1 (~5 um at the tool) must give mN, not the
  // +-mu N square wave of a rigid stick against the servos' velocity constraints (5.6 N before).
  double ft, ratio;
  press_with_ripple(1e-5, 5.0, &ft, &ratio);
  EXPECT_LT(ft, 0.05);
}

TEST(Physics, TheToolCommandedToSlideOverThePadSlipsAtTheFrictionBound) {
  // 0.05 rad at 1 Hz on joint 1 drags the eraser over the pad: the friction row along the slide reaches
  // mu F_n (mu = sqrt(0.4 * 0.8), steel on foam) and never exceeds it.
  double ft, ratio;
  press_with_ripple(0.05, 1.0, &ft, &ratio);
  const double mu = std::sqrt(0.4 * 0.8);
  EXPECT_GT(ratio, 0.99 * mu);
  EXPECT_LT(ratio, mu * (1 + 1e-6));
}

TEST(Physics, AServoPushingIntoTheTableNeverExceedsItsEffortLimit) {
  // The rigid table's top 1 cm above the eraser face at q0: holding q0 would take ~1e4 N, so the drives
  // saturate. Motors run unbounded until they would exceed their bound, then the step is redone bounded
  // (sim.cpp): the torques must respect the limits in every step.
  SceneSpec sc = load("table.toml");
  sc.objects[0].pose.translation().z() = 0.51 - 0.02;
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  const Command c = hold_at(sc.robot.q0);
  double worst_ratio = 0;
  for (int k = 0; k < 1000; ++k) {
    s.step(&c, false);
    for (int i = 0; i < s.num_joints(); ++i) {
      const double bound = s.model().joint_def(i).effort - sc.servo.coulomb;
      worst_ratio = std::max(worst_ratio, std::fabs(s.tau(i)) / bound);
    }
  }
  EXPECT_TRUE(s.objects()[0].in_contact);
  EXPECT_GT(worst_ratio, 0.99);           // some drive really is at its limit
  // and none beyond it, up to the LCP's rounding (tau is the feedback projected on the pre-step axis).
  EXPECT_LT(worst_ratio, 1.0 + 1e-9);
}

// The compliant pad with a free 1 kg steel box resting on it (no robot): the scene of the contact-row tests.
SceneSpec PadWithSteelBox() {
  SceneSpec sc = load("compliant_surface.toml");
  sc.has_robot = false;
  sc.objects.push_back(test::free_box("box", Eigen::Vector3d(0.05, 0.05, 0.02), 1.0, "steel",
                                      Eigen::Vector3d(0.5, -0.5, 0.505 + 0.01)));
  return sc;
}

TEST(Physics, ABoxPushedHarderThanItsFrictionSlidesWithCoulombFriction) {
  // Contacts run with unbounded rows while they stick (sim.cpp); a slipping one must fall back to the friction
  // pyramid. A 1 kg box settled on the pad, then pushed along x with twice mu m g: it must slide with
  // a = F/m - mu g (every corner slips; x is one of ODE's pyramid directions for a z normal). Kept sticking,
  // it would not move at all.
  SceneSpec sc = PadWithSteelBox();
  const ObjectSpec& box = sc.objects.back();
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  for (int k = 0; k < 3000; ++k) s.step(nullptr, false);  // settled: 4.9 mm into the pad
  double kk, c, mu;
  MaterialTable t;
  for (const auto& m : sc.materials) t.add(m);
  t.add(Material{"steel", 1e7, 1e4, 0.4});
  t.pair(t.find("foam"), t.find("steel"), &kk, &c, &mu);
  const double push = 2.0 * mu * box.mass * kG;
  s.set_external_force(1, Eigen::Vector3d(push, 0, 0));
  for (int k = 0; k < 100; ++k) s.step(nullptr, false);  // sliding established
  const double v0 = s.objects()[1].v.x();
  constexpr int kSteps = 100;
  for (int k = 0; k < kSteps; ++k) {
    s.step(nullptr, false);
    // The pad's reaction: no more friction than mu times its normal force. Checked in the world frame while
    // the contact normals are those of the sliding box's faces (it pitches by ~1e-3 rad on the soft pad),
    // hence 1 % (a box kept sticking would need 100 % more).
    const Eigen::Vector3d f = s.objects()[0].force;
    EXPECT_LE(std::hypot(f.x(), f.y()), 1.01 * mu * std::fabs(f.z()));
  }
  const double a = (s.objects()[1].v.x() - v0) / (kSteps * sc.dt_control);
  // Steady sliding: the pad carries m g (1e-3 covers its residual bounce), friction mu m g.
  EXPECT_GT(s.objects()[1].v.x(), 0.5);
  EXPECT_NEAR(a, push / box.mass - mu * kG, 1e-2 * mu * kG);
}

TEST(Physics, AContactNeverPulls) {
  // The unbounded normal row of a pressing contact may not hold a body that is pulled away: a 1 kg box
  // settled on the pad and pulled up with 2 m g leaves it (net 1 g upwards once the pad has pushed it off).
  SceneSpec sc = PadWithSteelBox();
  const ObjectSpec& box = sc.objects.back();
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  for (int k = 0; k < 3000; ++k) s.step(nullptr, false);
  ASSERT_TRUE(s.objects()[0].in_contact);
  const double z0 = s.objects()[1].pose.translation().z();
  s.set_external_force(1, Eigen::Vector3d(0, 0, 2.0 * box.mass * kG));
  for (int k = 0; k < 200; ++k) {
    s.step(nullptr, false);
    // The box presses the pad down (force on the pad <= 0 along z); a contact that pulled would lift it.
    EXPECT_LE(s.objects()[0].force.z(), 1e-9) << "step " << k;
  }
  // 0.2 s at >= 1 g up: more than 0.5 g t^2 / 2 = 0.1 m above the settled pose, out of contact.
  EXPECT_GT(s.objects()[1].pose.translation().z() - z0, 0.1);
  EXPECT_FALSE(s.objects()[0].in_contact);
}

TEST(Physics, EveryJointDrivenToEitherLimitStopsThere) {
  // Each joint in turn commanded to its lower and upper limit in free space: the servo runs it into ODE's stop.
  // At a stop ODE applies the motor's bound as an explicit torque, so a motor left unbounded there pushed
  // with an infinite torque (NaN: ODE aborted the process for joint 2 up, joint 3 up, joint 6 down).
  SceneSpec sc = load("table.toml");
  sc.objects.clear();
  for (int j = 0; j < 7; ++j) {
    for (const bool upper : {false, true}) {
      Sim s;
      std::string err;
      ASSERT_TRUE(s.init(sc, 1, &err)) << err;
      Command c = hold_at(sc.robot.q0);
      const auto& jd = s.model().joint_def(j);
      const double stop = std::clamp(upper ? jd.upper : jd.lower, -M_PI, M_PI);
      c.q_cmd[static_cast<size_t>(j)] = upper ? jd.upper : jd.lower;
      int at_limit = 0;
      for (int k = 0; k < 1500; ++k) {
        s.step(&c, false);
        at_limit += s.servo().at_limit(j) ? 1 : 0;
      }
      EXPECT_EQ(s.faults(), 0u) << "joint " << j + 1 << (upper ? " up" : " down");
      EXPECT_GT(at_limit, 0) << "joint " << j + 1 << (upper ? " up" : " down");
      // Held at the stop: the stop's ERP leaves ~1e-4 rad of penetration under the drive's bound (1 mrad band).
      EXPECT_NEAR(s.q(j), stop, 1e-3) << "joint " << j + 1 << (upper ? " up" : " down");
    }
  }
}

TEST(Physics, TheErpCfmMappingIsTheSpringDamperOfTheOdeManual) {
  const ContactParams p = contact_from_spring(2000.0, 30.0, 1e-3);
  EXPECT_DOUBLE_EQ(p.erp, 2.0 / 32.0);
  EXPECT_DOUBLE_EQ(p.cfm, 1.0 / 32.0);
  // The spring constant ODE realises: k = ERP / (h CFM).
  EXPECT_NEAR(p.erp / (1e-3 * p.cfm), 2000.0, 1e-9);
}

// Press the pump head with a free pusher, the force ramped over 0.5 s like a hand pressing, not an impact (whose
// spike would be "too hard" by itself); returns the events.
std::vector<Event> press_pump(double force_N, double* travel) {
  test::PumpBench b;
  b.run(2000, [&](int k) { return force_N * std::min(1.0, k / 500.0); });
  *travel = b.travel();
  return b.events;
}

bool has(const std::vector<Event>& ev, Event::Kind k, const std::string& word) {
  for (const auto& e : ev)
    if (e.kind == k && e.reason.find(word) != std::string::npos) return true;
  return false;
}

TEST(Physics, ThePumpDispensesAtItsTravelAndIsTooHardAboveItsForceLimit) {
  double travel;
  // 3 N is below the 4 N preload: the head does not move.
  auto ev = press_pump(3.0, &travel);
  EXPECT_LT(travel, 1e-4);
  EXPECT_FALSE(has(ev, Event::kSuccess, "dispensed"));
  // 13 N: spring balance (push + pusher and head weights) at 13.59 N / 800 N/m - 5 mm preload = 12.0 mm,
  // past the 10 mm dispense travel, below the 25 N limit.
  ev = press_pump(13.0, &travel);
  EXPECT_NEAR(travel, (13.0 + 0.06 * kG) / 800.0 - 0.005, 1e-5);  // the slider is exact; 10 um margin
  EXPECT_TRUE(has(ev, Event::kSuccess, "dispensed"));
  EXPECT_FALSE(has(ev, Event::kFailure, "too hard"));
  // 40 N: the head bottoms out at 15 mm and the housing's stop takes the rest: too hard.
  ev = press_pump(40.0, &travel);
  EXPECT_NEAR(travel, 0.015, 5e-4);
  EXPECT_TRUE(has(ev, Event::kFailure, "too hard"));
}

}  // namespace
}  // namespace tao::sim
