// Scene files: the shipped ones load; broken ones are refused with a message naming the key.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>

#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {
namespace {

using test::kScenes;

std::string write_tmp(const std::string& text) {
  static int n = 0;
  const std::string path = ::testing::TempDir() + "/tao_scene_" + std::to_string(n++) + ".toml";
  std::ofstream(path) << text;
  return path;
}

TEST(Scene, EveryShippedSceneLoadsAndBuilds) {
  for (const char* name : {"table.toml", "compliant_surface.toml", "tasks/pump.toml", "tasks/wipe.toml"}) {
    SceneSpec sc;
    std::string err;
    ASSERT_TRUE(load_scene(kScenes + name, &sc, &err)) << name << ": " << err;
    Sim s;
    ASSERT_TRUE(s.init(sc, 0, &err)) << name << ": " << err;
    EXPECT_EQ(s.num_joints(), 7) << name;
    EXPECT_TRUE(s.model().has_ft()) << name;
    EXPECT_EQ(s.model().tree().skipped_meshes, 0) << name;
    for (int k = 0; k < 10; ++k) s.step(nullptr, false);
    EXPECT_FALSE(s.done());
  }
}

TEST(Scene, TheArmAtItsInitialPoseReadsBackTheJointValuesOfTheSceneFile) {
  SceneSpec sc;
  std::string err;
  ASSERT_TRUE(load_scene(kScenes + "table.toml", &sc, &err)) << err;
  Sim s;
  ASSERT_TRUE(s.init(sc, 0, &err)) << err;
  // ODE's hinge angles after placing the bodies by forward kinematics: sign and zero of every joint.
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(s.q(i), sc.robot.q0[static_cast<size_t>(i)], 1e-9) << "joint " << i + 1;
  // And FK of those values equals the ODE bodies' link poses.
  const Model& m = s.model();
  const auto T = m.fk(sc.robot.q0);
  for (int l = 0; l < static_cast<int>(T.size()); ++l)
    EXPECT_LT((T[static_cast<size_t>(l)].matrix() - m.link_pose(l).matrix()).norm(), 1e-9) << m.tree().links[static_cast<size_t>(l)].name;
}

TEST(Scene, BrokenFilesAreRefusedWithTheKeyInTheMessage) {
  struct Case {
    const char* text;
    const char* must_mention;
  };
  const Case cases[] = {
      {"[physics]\ndt_control = 0.001\nsubstep = 2\n", "physics.substep"},         // typo: unknown key
      {"[physics]\ndt_control = -1.0\n", "physics.dt_control"},                    // out of range
      {"[physics]\ndt_control = \"fast\"\n", "physics.dt_control"},                // wrong type
      {"[physics\n", "tao_scene"},                                                  // bad TOML: file:line
      {"[[object]]\nname = \"a\"\nkind = \"torus\"\n", "object[0].kind"},
      {"[[object]]\nname = \"a\"\nkind = \"box\"\nsize = [0.1, 0.1]\n", "object[0].size"},
      {"[[object]]\nname = \"a\"\nkind = \"box\"\nsize = [0.1, 0.1, 0.1]\nfixed = false\n", "object[0].mass"},
      {"[[object]]\nname = \"p\"\nkind = \"pump\"\nsize = [0.1,0.1,0.1]\ntravel_max = 0.01\ndispense_travel = 0.02\n",
       "dispense_travel"},
      {"[[perturbation]]\nkind = \"push\"\nobject = \"ghost\"\n", "perturbation[0].object"},
      {"[ft_sensor]\nnoise_sigma = [0, 0, 0, 0, 0, nan]\n", "ft_sensor.noise_sigma"},
      {"[robot]\nurdf = \"x.urdf\"\nft_model = \"kalman\"\n", "robot.ft_model"},
  };
  for (const auto& c : cases) {
    SceneSpec sc;
    std::string err;
    EXPECT_FALSE(load_scene(write_tmp(c.text), &sc, &err)) << c.text;
    EXPECT_NE(err.find(c.must_mention), std::string::npos) << "message '" << err << "' for\n" << c.text;
  }
  SceneSpec sc;
  std::string err;
  EXPECT_FALSE(load_scene("/nonexistent/scene.toml", &sc, &err));
  EXPECT_FALSE(err.empty());
}

TEST(Scene, SeededMutationsOfASceneFileNeverCrashTheLoaderOrTheBuilder) {
  // A small fuzz: flip, drop and duplicate bytes of a real scene file; every result must be a clean accept or
  // a refusal with a message (the ASan+UBSan build runs this too). Accepted ones must also build and step.
  std::ifstream f(kScenes + "tasks/wipe.toml");  // a task scene: its [task] tables are fuzzed too
  std::string base((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(base.empty());
  // The mutants live in the temp dir: make the scene's relative URDF paths absolute first.
  for (size_t at; (at = base.find("\"../../../")) != std::string::npos;) base.replace(at, 10, "\"" TAO_SOURCE_DIR "/");
  Rng rng(2024);
  int refused = 0, accepted = 0;
  for (int trial = 0; trial < 150; ++trial) {
    std::string text = base;
    const int edits = 1 + static_cast<int>(rng.next_u64() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t pos = static_cast<size_t>(rng.next_u64() % text.size());
      switch (rng.next_u64() % 3) {
        case 0: text[pos] = static_cast<char>(rng.next_u64() % 128); break;
        case 1: text.erase(pos, 1 + rng.next_u64() % 8); break;
        default: text.insert(pos, text.substr(pos, 1 + rng.next_u64() % 8)); break;
      }
    }
    const std::string path = ::testing::TempDir() + "/tao_scene_fuzz.toml";
    std::ofstream(path) << text;
    SceneSpec sc;
    std::string err;
    if (!load_scene(path, &sc, &err)) {
      EXPECT_FALSE(err.empty());
      ++refused;
      continue;
    }
    Sim s;
    if (s.init(sc, 0, &err)) {
      for (int k = 0; k < 5; ++k) s.step(nullptr, false);
      ++accepted;
    } else {
      EXPECT_FALSE(err.empty());
      ++refused;
    }
  }
  std::remove((::testing::TempDir() + "/tao_scene_fuzz.toml").c_str());
  EXPECT_GT(refused, 0);   // the mutations do break files
  EXPECT_GT(accepted, 0);  // and the unmutated paths still resolve (some mutants stay valid)
  std::printf("scene fuzz: %d refused, %d accepted and stepped\n", refused, accepted);
}

TEST(Scene, PerturbationsComeFromTheSeedAndPushFreeObjects) {
  SceneSpec sc;
  std::string err;
  ASSERT_TRUE(load_scene(kScenes + "table.toml", &sc, &err)) << err;
  sc.has_robot = false;
  sc.objects.push_back(test::free_box("box", Eigen::Vector3d(0.05, 0.05, 0.05), 0.5, "wood",
                                      Eigen::Vector3d(0.55, -0.3, 0.40 + 0.025)));
  PerturbationSpec jitter;
  jitter.kind = "pose_noise";
  jitter.object = "box";
  jitter.xyz_sigma = Eigen::Vector3d(0.01, 0.01, 0);
  PerturbationSpec push;
  push.kind = "push";
  push.object = "box";
  push.force = Eigen::Vector3d(5.0, 0, 0);  // 5 N > mu m g = 0.5 x 0.5 kg x 9.81 = 2.45 N (wood/wood): it slides
  push.t_start = 0.1;
  push.t_end = 0.3;
  sc.perturbations = {jitter, push};
  auto x_after = [&](uint64_t seed, double* x0) {
    Sim s;
    std::string e;
    EXPECT_TRUE(s.init(sc, seed, &e)) << e;
    s.step(nullptr, false);
    *x0 = s.objects()[1].pose.translation().x();
    for (int k = 0; k < 500; ++k) s.step(nullptr, false);
    return s.objects()[1].pose.translation().x();
  };
  double a0, b0, c0;
  const double a = x_after(1, &a0), b = x_after(1, &b0), c = x_after(2, &c0);
  EXPECT_EQ(a0, b0);  // same seed, same jitter
  EXPECT_NE(a0, c0);  // another seed, another one
  EXPECT_NEAR(a0, 0.55, 0.05);
  EXPECT_EQ(a, b);
  EXPECT_GT(a - a0, 0.01);  // the push made it slide along +x
  (void)c;
}

TEST(Scene, TheLeftArmIsEmulatedFromTheSameUrdfByNamingIt) {
  std::ifstream f(kScenes + "table.toml");
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  for (size_t at; (at = text.find("\"../../")) != std::string::npos;) text.replace(at, 7, "\"" TAO_SOURCE_DIR "/");
  text.replace(text.find("arm = \"right\""), 13, "arm = \"left\"");
  SceneSpec sc;
  std::string err;
  ASSERT_TRUE(load_scene(write_tmp(text), &sc, &err)) << err;
  sc.objects.clear();
  Sim s;
  ASSERT_TRUE(s.init(sc, 0, &err)) << err;
  ASSERT_EQ(s.num_joints(), 7);
  EXPECT_EQ(s.model().joint_def(0).name, "idx05_left_arm_joint1");
  EXPECT_EQ(s.model().joint_def(6).name, "idx11_left_arm_joint7");
  EXPECT_EQ(s.model().tree().links[static_cast<size_t>(s.model().ft_sensor_link())].name, "left_ft_sensor_link");
  EXPECT_NEAR(s.model().tool_inertial().mass, 0.26, 1e-9);  // mount plate 0.06 + eraser 0.2 kg (urdf/)
}

TEST(Scene, AMissingOrBrokenUrdfIsAnErrorNotACrash) {
  SceneSpec sc;
  std::string err;
  ASSERT_TRUE(load_scene(kScenes + "table.toml", &sc, &err)) << err;
  sc.robot.urdf = "/nonexistent.urdf";
  Sim a;
  EXPECT_FALSE(a.init(sc, 0, &err));
  EXPECT_NE(err.find("nonexistent"), std::string::npos);
  sc.robot.urdf = write_tmp("<robot name='x'><link name='a'/><joint name='j' type='revolute'>");
  Sim b;
  EXPECT_FALSE(b.init(sc, 0, &err));
  SceneSpec sc2;
  ASSERT_TRUE(load_scene(kScenes + "table.toml", &sc2, &err)) << err;
  sc2.robot.q0.resize(3);
  Sim c;
  EXPECT_FALSE(c.init(sc2, 0, &err));
  EXPECT_NE(err.find("q0"), std::string::npos);
}

}  // namespace
}  // namespace tao::sim
