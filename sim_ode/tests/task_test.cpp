// Tasks (task.hpp): the scene selects one; its outcome is data, and each status change is an episode event.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>

#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {
namespace {

using test::kScenes;
using test::load;
constexpr double kG = 9.81;

using test::PumpBench;

// A hand's press: ramped over 0.5 s (an impact's spike would be "too hard" by itself), held, then let go.
double press(int k, double force_N, int release_at) {
  return k >= release_at ? 0.0 : force_N * std::min(1.0, k / 500.0);
}

TEST(Task, AScenesTaskIsTheOneItNamesAndPhysicsScenesHaveNone) {
  Sim pump, table;
  std::string err;
  ASSERT_TRUE(pump.init(load("tasks/pump.toml"), 0, &err)) << err;
  ASSERT_NE(pump.task(), nullptr);
  EXPECT_STREQ(pump.task()->name(), "pump");
  EXPECT_EQ(pump.task()->outcome().status, TaskOutcome::Status::kPending);
  ASSERT_TRUE(table.init(load("table.toml"), 0, &err)) << err;
  EXPECT_EQ(table.task(), nullptr);
}

TEST(Task, ThePumpsSuccessIsItsTravelAndItBecomesFinalWhenTheHeadIsReleased) {
  PumpBench b;
  // 13 N: the spring balances push + pusher and head weights at (13 + 0.06 g) / 800 N/m - 5 mm = 12.0 mm.
  const double travel = (13.0 + 0.06 * kG) / 800.0 - 0.005;
  b.run(1500, [](int k) { return press(k, 13.0, 100000); });
  const TaskOutcome& o = b.s.task()->outcome();
  EXPECT_EQ(o.status, TaskOutcome::Status::kSuccess);
  EXPECT_EQ(o.code, "dispensed");
  EXPECT_FALSE(o.final);  // still pressed
  EXPECT_EQ(o.criterion, "head travel [m]");
  EXPECT_EQ(o.threshold, 0.010);
  // The deepest travel: the settled one, plus the overshoot when the ramp stops. The head (+ pusher, 60 g) then
  // moves at the ramp's rate v = 13 N / 0.5 s / 800 N/m and swings about the new balance with amplitude at most
  // v / omega, omega = sqrt(k / m) (damping only shrinks it).
  const double v_ramp = 13.0 / 0.5 / 800.0, omega = std::sqrt(800.0 / 0.06);
  EXPECT_GE(o.value, travel - 1e-5);
  EXPECT_LE(o.value, travel + v_ramp / omega);
  EXPECT_GE(o.value, b.travel());
  ASSERT_EQ(b.count(Event::kSuccess), 1);
  EXPECT_EQ(b.events.back().reason, o.reason);
  EXPECT_NE(o.reason.find("pump: dispensed (travel 10."), std::string::npos) << o.reason;
  b.run(1000, [](int) { return 0.0; });  // let go: the spring returns the head
  EXPECT_TRUE(b.s.task()->outcome().final);
  EXPECT_EQ(b.s.task()->outcome().status, TaskOutcome::Status::kSuccess);
  EXPECT_EQ(b.count(Event::kSuccess), 1);  // final is not a second event
  EXPECT_EQ(b.count(Event::kFailure), 0);
}

TEST(Task, PressingThePumpTooHardIsAFinalFailureThatNamesTheForce) {
  PumpBench b;
  b.run(2000, [](int k) { return press(k, 40.0, 100000); });
  const TaskOutcome& o = b.s.task()->outcome();
  EXPECT_EQ(o.status, TaskOutcome::Status::kFailure);
  EXPECT_EQ(o.code, "too_hard");
  EXPECT_TRUE(o.final);
  EXPECT_EQ(o.criterion, "head force [N]");
  EXPECT_EQ(o.threshold, 25.0);
  EXPECT_GT(o.value, 25.0);
  // On the way down it dispensed first (10 mm at ~12.5 N), then the stop took the rest: both events, in order.
  ASSERT_EQ(b.count(Event::kSuccess), 1);
  ASSERT_EQ(b.count(Event::kFailure), 1);
  EXPECT_EQ(b.events.back().kind, Event::kFailure);
  EXPECT_EQ(b.events.back().reason, o.reason);
}

TEST(Task, APressThatNeverReachesTheDispensingTravelIsNotPressedAtTheDurationLimit) {
  PumpBench b(1.0);
  b.run(2000, [](int k) { return press(k, 3.0, 100000); });  // 3 N < 4 N preload: the head does not move
  EXPECT_TRUE(b.s.done());
  const TaskOutcome& o = b.s.task()->outcome();
  EXPECT_EQ(o.status, TaskOutcome::Status::kFailure);
  EXPECT_EQ(o.code, "not_pressed");
  EXPECT_TRUE(o.final);
  EXPECT_EQ(o.criterion, "head travel [m]");
  EXPECT_LT(o.value, 1e-4);
  ASSERT_GE(b.events.size(), 2u);
  EXPECT_EQ(b.events.back().kind, Event::kEnd);
  EXPECT_EQ(b.events.back().reason, "duration limit");
  EXPECT_EQ(b.events[b.events.size() - 2].kind, Event::kFailure);
  EXPECT_NE(b.events[b.events.size() - 2].reason.find("not pressed far enough"), std::string::npos);
  EXPECT_EQ(b.count(Event::kSuccess), 0);
}

std::string pump_text() {
  std::ifstream f(kScenes + "tasks/pump.toml");
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

TEST(Task, TheSceneFileAndItsTaskMustAgree) {
  struct Case {
    std::string text;
    const char* must_mention;
  };
  const std::string pump = pump_text();
  const std::string no_task = pump.substr(0, pump.find("[task]")) + pump.substr(pump.find("[episode]"));
  std::string two = pump;
  two.insert(two.find("[task]"), "[[object]]\nname = \"pump2\"\nkind = \"pump\"\nsize = [0.06, 0.06, 0.08]\n\n");
  const Case cases[] = {
      {no_task, "object[1].kind: a pump needs [task] name = \"pump\""},
      {two, "object[2].kind: the pump task runs one pump"},
      {"[task]\nname = \"juggle\"\n", "task.name: \"juggle\": allowed \"pump\""},
      {"[task]\n", "task.name: missing"},
      {"[task]\nname = \"pump\"\n", "task.name: the pump task needs an object of kind \"pump\""},
  };
  for (const auto& c : cases) {
    SceneSpec sc;
    std::string err;
    EXPECT_FALSE(load_scene_text(c.text, kScenes + "case.toml", &sc, &err)) << c.text;
    EXPECT_NE(err.find(c.must_mention), std::string::npos) << "message '" << err << "'";
  }
  // Built in code (tests, tools) without a task: the Sim refuses the pump as well.
  SceneSpec sc = load("tasks/pump.toml");
  sc.task.name.clear();
  Sim s;
  std::string err;
  EXPECT_FALSE(s.init(sc, 0, &err));
  EXPECT_NE(err.find("names no [task]"), std::string::npos) << err;
}

TEST(Task, ASceneFromTextIsTheSameAsFromItsFileAndNonAsciiIsRefused) {
  SceneSpec a, b;
  std::string err;
  ASSERT_TRUE(load_scene(kScenes + "tasks/pump.toml", &a, &err)) << err;
  ASSERT_TRUE(load_scene_text(pump_text(), kScenes + "tasks/pump.toml", &b, &err)) << err;
  EXPECT_EQ(a.task.name, "pump");
  EXPECT_EQ(b.task.name, a.task.name);
  EXPECT_EQ(b.robot.urdf, a.robot.urdf);  // relative paths resolve against `path` alike
  EXPECT_EQ(b.objects.size(), a.objects.size());
  EXPECT_FALSE(load_scene_text("[scene]\nname = \"caf\xc3\xa9\"\n", "x.toml", &b, &err));
  EXPECT_EQ(err, "x.toml:2:12: byte 0xc3: a scene file is printable ASCII (tab, CR, LF allowed)");
}

}  // namespace
}  // namespace tao::sim
