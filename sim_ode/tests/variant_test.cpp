// The tasks' trial conditions (variant.hpp): ID draws from the seed within the scene's ranges, in a fixed order;
// OOD applies exactly its perturbation on top; bad parameter paths are refused at load time.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"
#include "tao/sim/variant.hpp"

namespace tao::sim {
namespace {

using test::load;

SceneSpec variant(const char* scene, Variant v, uint64_t seed) {
  SceneSpec sc = load(scene);
  std::string err;
  EXPECT_TRUE(apply_variant(&sc, v, seed, &err)) << err;
  return sc;
}

const ObjectSpec& object(const SceneSpec& sc, const std::string& name) {
  for (const auto& o : sc.objects)
    if (o.name == name) return o;
  ADD_FAILURE() << "no object " << name;
  return sc.objects.front();
}

// The top of the pump's head [m]: housing centre + half its height + the head.
double head_top(const SceneSpec& sc) {
  const ObjectSpec& p = object(sc, "pump");
  return p.pose.translation().z() + 0.5 * p.size.z() + p.pump.head_size.z();
}

TEST(Variant, NominalIsTheSceneAsWrittenAndNamesNoConditions) {
  const SceneSpec file = load("tasks/pump.toml");
  const SceneSpec nominal = variant("tasks/pump.toml", Variant::kNominal, 7);
  EXPECT_EQ(nominal.task.variant, "nominal");
  EXPECT_TRUE(nominal.task.conditions.empty());
  EXPECT_EQ(head_top(nominal), head_top(file));
  EXPECT_EQ(object(nominal, "pump").pump.spring_k, object(file, "pump").pump.spring_k);
}

TEST(Variant, IdDrawsEveryEntryWithinItsRangeInFileOrderAndTheSameSeedDrawsTheSame) {
  const SceneSpec file = load("tasks/pump.toml");
  const ObjectSpec& p0 = object(file, "pump");
  std::set<double> xs;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    const SceneSpec a = variant("tasks/pump.toml", Variant::kId, seed);
    const SceneSpec b = variant("tasks/pump.toml", Variant::kId, seed);
    const ObjectSpec& p = object(a, "pump");
    ASSERT_EQ(a.task.conditions, b.task.conditions);
    EXPECT_EQ(p.pose.translation(), object(b, "pump").pose.translation());
    // One condition per parameter of each entry (the height entry moves two), in the file's order.
    ASSERT_EQ(a.task.conditions.size(), 8u);
    EXPECT_EQ(a.task.conditions[0].rfind("object.pump.x += ", 0), 0u) << a.task.conditions[0];
    EXPECT_EQ(a.task.conditions[7].rfind("material.felt.stiffness *= ", 0), 0u) << a.task.conditions[7];
    const Eigen::Vector3d d = p.pose.translation() - p0.pose.translation();
    EXPECT_LE(std::fabs(d.x()), 0.025);
    EXPECT_LE(std::fabs(d.y()), 0.025);
    // The bottle grows from the table: its bottom stays, its top moves by the drawn height change.
    const double dh = p.size.z() - p0.size.z();
    EXPECT_LE(std::fabs(dh), 0.01 + 1e-12);
    EXPECT_NEAR(d.z(), 0.5 * dh, 1e-12);
    EXPECT_NEAR(head_top(a) - head_top(file), dh, 1e-12);
    // Yaw about the vertical: the slider axis (the pose's z) stays vertical, the turn within +-0.26 rad.
    EXPECT_NEAR(p.pose.linear().col(2).z(), 1.0, 1e-12);
    EXPECT_LE(std::acos(std::clamp(p.pose.linear().col(0).dot(p0.pose.linear().col(0)), -1.0, 1.0)), 0.26 + 1e-9);
    EXPECT_GE(p.pump.spring_k, 0.8 * 800.0 - 1e-9);
    EXPECT_LE(p.pump.spring_k, 1.2 * 800.0 + 1e-9);
    EXPECT_GE(p.pump.preload, 0.004);
    EXPECT_LE(p.pump.preload, 0.006);
    xs.insert(d.x());
  }
  EXPECT_EQ(xs.size(), 40u);  // every seed draws its own conditions
}

TEST(Variant, TheConditionsStreamIsNotTheSensorNoiseStream) {
  // Same seed: the same conditions whatever else draws from the seed (the Sim's Rng is seeded with the seed
  // itself, the conditions with seed ^ kConditionStream).
  const SceneSpec a = variant("tasks/pump.toml", Variant::kId, 3);
  Rng noise(3), cond(3 ^ kConditionStream);
  EXPECT_NE(noise.uniform(), cond.uniform());
  const double u0 = Rng(3 ^ kConditionStream).uniform();
  EXPECT_NEAR(object(a, "pump").pose.translation().x() - 0.46, -0.025 + 0.05 * u0, 1e-12);
}

TEST(Variant, OodIsTheSameIdDrawWithTheBottle25MillimetresTaller) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const SceneSpec id = variant("tasks/pump.toml", Variant::kId, seed);
    const SceneSpec ood = variant("tasks/pump.toml", Variant::kOod, seed);
    EXPECT_EQ(ood.task.variant, "ood");
    EXPECT_NEAR(head_top(ood) - head_top(id), 0.025, 1e-12);
    EXPECT_NEAR(object(ood, "pump").pose.translation().x(), object(id, "pump").pose.translation().x(), 0);
    EXPECT_EQ(object(ood, "pump").pump.spring_k, object(id, "pump").pump.spring_k);
    ASSERT_EQ(ood.task.conditions.size(), id.task.conditions.size() + 2);
    EXPECT_EQ(ood.task.conditions.back(), "object.pump.z += 0.0125 (ood)");
    // And the built world has the head there (truth: the head's centre, 1 cm below its top).
    Sim s;
    std::string err;
    ASSERT_TRUE(s.init(ood, seed, &err)) << err;
    const ObjectState& head = s.objects()[static_cast<size_t>(s.object_index("pump"))];
    EXPECT_NEAR(head.pose.translation().z() + 0.5 * head.size.z(), head_top(ood), 1e-9);
    EXPECT_EQ(head.size, object(ood, "pump").pump.head_size);
  }
}

TEST(Variant, OodWipeSwapsTheEraserForTheSmallerTallerSofterOne) {
  const SceneSpec id = variant("tasks/wipe.toml", Variant::kId, 5);
  const SceneSpec ood = variant("tasks/wipe.toml", Variant::kOod, 5);
  EXPECT_NE(id.robot.tool.find("urdf/tools/eraser.urdf"), std::string::npos) << id.robot.tool;
  EXPECT_NE(ood.robot.tool.find("urdf/tools/eraser_foam.urdf"), std::string::npos) << ood.robot.tool;
  EXPECT_EQ(ood.robot.tool_material, "foam_pad");
  // The built tools: the pad box's footprint and its face's distance from the mount; the pad's stiffness.
  double face[2], area[2], k[2];
  const SceneSpec* specs[2] = {&id, &ood};
  for (int v = 0; v < 2; ++v) {
    Sim s;
    std::string err;
    ASSERT_TRUE(s.init(*specs[v], 5, &err)) << err;
    dGeomID pad = nullptr;
    for (dGeomID g : s.model().geoms())
      if (s.model().is_tool_geom(g) && dGeomGetClass(g) == dBoxClass) pad = g;
    ASSERT_NE(pad, nullptr);
    dVector3 L;
    dGeomBoxGetLengths(pad, L);
    area[v] = L[0] * L[1];
    // The face's distance from the tool mount along the tool axis: the pad's centre + half its height.
    const Pose mount = s.model().link_pose(s.model().link_index("right_tool_mount_link"));
    const dReal* c = dGeomGetPosition(pad);
    face[v] = (mount.inverse() * Eigen::Vector3d(c[0], c[1], c[2])).z() + 0.5 * L[2];
    for (const auto& m : specs[v]->materials)
      if (m.name == specs[v]->robot.tool_material) k[v] = m.stiffness;
  }
  EXPECT_NEAR(area[0], 0.15 * 0.05, 1e-12);
  EXPECT_NEAR(area[1], 0.11 * 0.045, 1e-12);
  EXPECT_NEAR(face[0], 0.09, 1e-9);
  EXPECT_NEAR(face[1] - face[0], 0.025, 1e-9);  // contact comes 25 mm earlier
  EXPECT_NEAR(k[1] / k[0], 0.5, 0.13);           // half as stiff (the ID felt is drawn +-25 %)
}

TEST(Variant, ParameterPathsThatNameNothingAreErrorsOfTheSceneFile) {
  const std::string base = "[[object]]\nname = \"b\"\nkind = \"box\"\nsize = [0.3, 0.2, 0.01]\n"
                           "[task]\nname = \"wipe\"\n[task.params]\nboard = \"b\"\nmarks = [[0, 0, 0.1, 0, 0.01]]\n";
  struct Case {
    const char* entry;
    const char* must_mention;
  };
  const Case cases[] = {
      {"[[task.id]]\nparam = \"object.ghost.x\"\nadd = [0.0, 0.1]\n", "no object named 'ghost'"},
      {"[[task.id]]\nparam = \"object.b.colour\"\nadd = [0.0, 0.1]\n", "object.b.colour: names no parameter"},
      {"[[task.id]]\nparam = \"object.b.size[3]\"\nadd = [0.0, 0.1]\n", "object.b.size[3]"},
      {"[[task.id]]\nparam = \"object.b.x\"\nadd = [0.1, 0.0]\n", "lo <= hi"},
      {"[[task.id]]\nparam = \"object.b.x\"\nadd = [0.0, 0.1]\nscale = [1.0, 1.1]\n", "exactly one of add, scale, set"},
      {"[[task.id]]\nparam = \"object.b.yaw\"\nset = [0.0, 0.1]\n", "a rotation takes add only"},
      {"[[task.id]]\nparam = \"object.b.size[0]\"\nadd = [-0.4, -0.4]\n", "must be positive"},
      {"[[task.ood]]\nparam = \"robot.tool\"\nadd = 1.0\n", "robot.tool: a text"},
      {"[[task.ood]]\nparam = \"material.nope.mu\"\nset = 0.3\n", "no [[material]] named 'nope'"},
      {"[[task.id]]\nparam = [\"object.b.x\", \"object.b.y\"]\ngain = [1.0]\nadd = [0.0, 0.1]\n", "one gain per param"},
  };
  for (const auto& c : cases) {
    SceneSpec sc;
    std::string err;
    EXPECT_FALSE(load_scene_text(base + c.entry, test::kScenes + "case.toml", &sc, &err)) << c.entry;
    EXPECT_NE(err.find(c.must_mention), std::string::npos) << "message '" << err << "' for\n" << c.entry;
  }
}

TEST(Variant, ATasksOwnParametersAreCheckedByTheTask) {
  SceneSpec sc;
  std::string err;
  const std::string text = "[[object]]\nname = \"board\"\nkind = \"box\"\nsize = [0.3, 0.2, 0.01]\n[task]\nname = \"wipe\"\n";
  EXPECT_FALSE(load_scene_text(text + "[task.params]\nmarks = [[0, 0, 0.1, 0, 0.01]]\nsponge = 1\n", "w.toml", &sc, &err));
  EXPECT_NE(err.find("task.params.sponge: unknown parameter of task 'wipe'"), std::string::npos) << err;
  EXPECT_FALSE(load_scene_text(text + "[task.params]\nmarks = [[0, 0, 0.1, 0]]\n", "w.toml", &sc, &err));
  EXPECT_NE(err.find("task.params.marks"), std::string::npos) << err;
  EXPECT_FALSE(load_scene_text(text + "[task.params]\nmarks = [[0, 0, 0.1, 0, 0.01]]\ncell = 2.0\n", "w.toml", &sc, &err));
  EXPECT_NE(err.find("task.params.cell: 2: allowed"), std::string::npos) << err;
  EXPECT_TRUE(load_scene_text(text + "[task.params]\nmarks = [[0, 0, 0.1, 0, 0.01]]\n", "w.toml", &sc, &err)) << err;
  EXPECT_EQ(sc.task.params.at("marks").cols, 5u);
}

}  // namespace
}  // namespace tao::sim
