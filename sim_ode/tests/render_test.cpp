// The cameras (sim_ode/src/render, tao/sim/cameras.hpp): the renderer's projection against the pinhole model,
// the lights' flicker, bit-identical frames per seed, each frame showing the state of its cycle, task textures
// and colours where the scene says, mesh visuals drawn like the primitive they replace, the mesh and camera file
// readers (strict, fuzzed), and a real-time rig that never waits for its renderer.
// The projection against an independent oracle (Pinocchio on the URDF) is tests/sim_ode/test_cameras.py.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <fstream>
#include <future>
#include <mutex>

#include "lights.hpp"
#include "mesh.hpp"
#include "sim_test_util.hpp"
#include "tao/sim/cameras.hpp"
#include "tao/sim/rng.hpp"

namespace tao::sim {
namespace {

using test::kScenes;
const std::string kCameras = TAO_SOURCE_DIR "/urdf/cameras.toml";

// A scene from text, as if it were a file in sim_ode/scenes (its relative paths resolve there).
SceneSpec scene_text(const std::string& toml) {
  SceneSpec sc;
  std::string err;
  EXPECT_TRUE(load_scene_text(toml, kScenes + "render_test.toml", &sc, &err)) << err;
  return sc;
}

// The table scene's robot (eraser, q0 10 cm above the table), without its objects, plus `extra` TOML.
std::string robot_scene(const std::string& extra) {
  return "[robot]\nurdf = \"../../urdf/g1_dual_arm.urdf\"\narm = \"right\"\ntool = \"../../urdf/tools/eraser.urdf\"\n"
         "q0 = [0.8376, -0.6519, -0.2373, 1.1103, 0.8930, 1.6900, 0.0]\n[episode]\nduration_s = 1000.0\n" +
         extra;
}

std::vector<CameraSpec> shipped_cameras() {
  std::vector<CameraSpec> c;
  std::string err;
  EXPECT_TRUE(load_cameras(kCameras, &c, &err)) << err;
  return c;
}

// A rig on `sim` collecting every image; kSync unless said.
struct Capture {
  CameraRig rig;
  std::vector<Image> images;
  bool init(const Sim& sim, std::vector<CameraSpec> cams, CameraOptions opt = {}, uint64_t seed = 0) {
    std::string err;
    const bool ok = rig.init(sim, std::move(cams), opt, seed, &err);
    EXPECT_TRUE(ok) << err;
    rig.set_sink([this](const Image& im) { images.push_back(im); });
    return ok;
  }
  const Image* get(const std::string& camera, int64_t cycle) const {
    for (const Image& im : images)
      if (im.camera == camera && im.cycle == cycle) return &im;
    return nullptr;
  }
};

// Pixel of world point p in camera c at pose T_world_optical (the pinhole of cameras.hpp).
Eigen::Vector2d project(const CameraSpec& c, const Pose& T_wo, const Eigen::Vector3d& p_w) {
  const Eigen::Vector3d p = T_wo.inverse() * p_w;
  return Eigen::Vector2d(c.fx * p.x() / p.z() + c.cx, c.fy * p.y() / p.z() + c.cy);
}

Pose camera_pose(const Sim& sim, const CameraSpec& c) { return sim.model().link_pose(sim.model().link_index(c.frame)); }

const uint8_t* pixel(const Image& im, int u, int v) { return &im.rgb[3 * (static_cast<size_t>(v) * im.width + u)]; }

// Centroid (pixel centres at +0.5) of the pixels whose red exceeds green and blue by 40; count in *n.
Eigen::Vector2d red_centroid(const Image& im, int* n) {
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  *n = 0;
  for (int v = 0; v < im.height; ++v)
    for (int u = 0; u < im.width; ++u) {
      const uint8_t* p = pixel(im, u, v);
      if (p[0] > std::max(p[1], p[2]) + 40) {
        s += Eigen::Vector2d(u + 0.5, v + 0.5);
        ++*n;
      }
    }
  return *n ? Eigen::Vector2d(s / *n) : s;
}

double mean_abs_diff(const Image& a, const Image& b) {
  double s = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) s += std::abs(static_cast<int>(a.rgb[i]) - static_cast<int>(b.rgb[i]));
  return s / static_cast<double>(a.rgb.size());
}

double mean_brightness(const Image& im) {
  double s = 0;
  for (uint8_t b : im.rgb) s += b;
  return s / static_cast<double>(im.rgb.size());
}

// A motion that moves every camera of the right arm: joints 1 and 4 swing at 1 Hz.
Command swing(const std::vector<double>& q0, int64_t k) {
  Command c = test::hold_at(q0);
  const double s = std::sin(2 * M_PI * 1.0 * static_cast<double>(k) * 1e-3);
  c.q_cmd[0] += 0.3 * s;
  c.q_cmd[3] -= 0.3 * s;
  return c;
}

TEST(Render, ThePinholeModelPlacesASphereWhereItsIntrinsicsSay) {
  // A red sphere at points given in the head camera's optical frame (pose from the emulator's own FK: this
  // checks the projection and view transform of the renderer; the pose against Pinocchio is the Python test).
  // An off-centre principal point and fx != fy catch a sign or a transposition in the projection matrix.
  std::vector<CameraSpec> cams;
  std::string err;
  ASSERT_TRUE(load_cameras_text("[[camera]]\nname = \"head\"\nchannel = \"H\"\nframe = \"head_camera_optical_frame\"\n"
                                "width = 160\nheight = 120\nfx = 100.0\nfy = 120.0\ncx = 70.3\ncy = 64.8\n",
                                "test.toml", &cams, &err))
      << err;
  Pose T_wo;
  {
    Sim probe;
    ASSERT_TRUE(probe.init(scene_text(robot_scene("")), 0, &err)) << err;
    T_wo = camera_pose(probe, cams[0]);
  }
  for (const Eigen::Vector3d& p_o : {Eigen::Vector3d(0, 0, 0.6), Eigen::Vector3d(0.25, -0.12, 0.7),
                                     Eigen::Vector3d(-0.3, 0.2, 0.8)}) {
    const Eigen::Vector3d p_w = T_wo * p_o;
    char obj[256];
    std::snprintf(obj, sizeof obj,
                  "[[object]]\nname = \"ball\"\nkind = \"sphere\"\nsize = [0.03, 0, 0]\nxyz = [%.17g, %.17g, %.17g]\n"
                  "colour = [1.0, 0.0, 0.0]\n",
                  p_w.x(), p_w.y(), p_w.z());
    Sim sim;
    ASSERT_TRUE(sim.init(scene_text(robot_scene(obj)), 0, &err)) << err;
    Capture cap;
    ASSERT_TRUE(cap.init(sim, cams));
    cap.rig.on_period(sim);
    ASSERT_EQ(cap.images.size(), 1u);
    int n = 0;
    const Eigen::Vector2d c = red_centroid(cap.images[0], &n);
    const Eigen::Vector2d want(100.0 * p_o.x() / p_o.z() + 70.3, 120.0 * p_o.y() / p_o.z() + 64.8);
    EXPECT_GT(n, 20) << "the sphere is not in the image";
    // 0.5 px: the centroid of a ~5 px disc, its MSAA edge thresholded symmetrically, lands within ~0.2 px.
    EXPECT_LT((c - want).norm(), 0.5) << "at " << p_o.transpose() << ": " << c.transpose() << " vs " << want.transpose();
  }
}

TEST(Render, AFlickeringLightChangesBrightnessByItsDepthAtItsFrequency) {
  // One light, no specular highlight, nothing saturated: every pixel is albedo x (ambient + diffuse n.l) x f(t),
  // so the image's mean brightness follows f(t) = 1 - depth (1 - cos(2 pi hz t + phase)) / 2 exactly (up to
  // 8-bit rounding, averaged over 27648 bytes).
  const double hz = 2.0, depth = 0.4;
  char light[256];
  std::snprintf(light, sizeof light,
                "[[light]]\ndirection = [0.3, 0.2, -1.0]\ndiffuse = 0.55\nambient = 0.25\nspecular = 0.0\n"
                "flicker_hz = %g\nflicker_depth = %g\n",
                hz, depth);
  const SceneSpec sc = scene_text(robot_scene(light));
  Sim sim;
  std::string err;
  ASSERT_TRUE(sim.init(sc, 7, &err)) << err;
  Capture cap;
  CameraOptions opt;
  opt.only = {"head"};
  ASSERT_TRUE(cap.init(sim, shipped_cameras(), opt, 7));
  const Command hold = test::hold_at(sc.robot.q0);
  cap.rig.on_period(sim);
  for (int k = 0; k < 3000; ++k) {
    sim.step(&hold, false);
    cap.rig.on_period(sim);
  }
  ASSERT_EQ(cap.images.size(), 91u);  // cycles 0, 33, ..., 2970
  std::vector<double> t, b;
  for (const Image& im : cap.images) {
    t.push_back(static_cast<double>(im.cycle) * 1e-3);
    b.push_back(mean_brightness(im));
  }
  // Least squares b = a + c cos(w t) + s sin(w t) at frequency f; its residual, and the depth it implies.
  auto fit = [&](double f, double* depth_out) {
    Eigen::MatrixXd A(static_cast<Eigen::Index>(t.size()), 3);
    Eigen::VectorXd y(static_cast<Eigen::Index>(t.size()));
    for (size_t i = 0; i < t.size(); ++i) {
      A.row(static_cast<Eigen::Index>(i)) << 1, std::cos(2 * M_PI * f * t[i]), std::sin(2 * M_PI * f * t[i]);
      y(static_cast<Eigen::Index>(i)) = b[i];
    }
    const Eigen::Vector3d x = A.colPivHouseholderQr().solve(y);
    const double amp = std::hypot(x(1), x(2));
    if (depth_out) *depth_out = 2 * amp / (x(0) + amp);  // a + amp = the steady brightness
    return (A * x - y).squaredNorm();
  };
  double measured = 0;
  fit(hz, &measured);
  EXPECT_NEAR(measured, depth, 0.01);
  double best_f = 0, best = HUGE_VAL;
  for (double f = 0.25; f < 14.9; f += 0.05) {  // below the 15.2 Hz Nyquist frequency of 30.3 Hz frames
    const double r = fit(f, nullptr);
    if (r < best) best = r, best_f = f;
  }
  EXPECT_NEAR(best_f, hz, 0.051);
  const double b_max = *std::max_element(b.begin(), b.end()), b_min = *std::min_element(b.begin(), b.end());
  EXPECT_NEAR(b_min / b_max, 1 - depth, 0.02);  // 1.5 periods sampled at 30 Hz reach the extremes to ~1 %
}

TEST(Render, FlickerIsDrawnFromTheSeedInTheDocumentedOrder) {
  LightSpec l;
  l.flicker_hz[0] = 4;
  l.flicker_hz[1] = 12;
  l.flicker_depth[0] = 0.2;
  l.flicker_depth[1] = 0.6;
  LightSpec steady;
  for (uint64_t seed : {1ull, 2ull, 99ull}) {
    const std::vector<render::Light> ls = render::make_lights({steady, l}, seed);
    Rng rng(seed ^ render::kLightStream);
    for (int skip = 0; skip < 3; ++skip) rng.uniform();  // the steady light's three draws
    const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
    EXPECT_DOUBLE_EQ(ls[1].hz, 4 + 8 * u1);
    EXPECT_DOUBLE_EQ(ls[1].depth, 0.2 + 0.4 * u2);
    EXPECT_DOUBLE_EQ(ls[1].phase, 2 * M_PI * u3);
    EXPECT_EQ(ls[0].factor(0.123), 1.0);  // no flicker: always full intensity
    for (double t = 0; t < 1; t += 0.01) {
      EXPECT_LE(ls[1].factor(t), 1.0);
      EXPECT_GE(ls[1].factor(t), 1.0 - ls[1].depth - 1e-12);
    }
  }
  EXPECT_NE(render::make_lights({l}, 1)[0].hz, render::make_lights({l}, 2)[0].hz);
}

// Every image of a lockstep run (the cameras' own thread) of the swing with a randomly phased flicker; the rig's
// statistics in *stats.
std::vector<Image> lockstep_run(uint64_t seed, int periods, bool cull = true, CameraStats* stats = nullptr) {
  const SceneSpec sc = scene_text(robot_scene(
      "[[light]]\nflicker_hz = [1.0, 3.0]\nflicker_depth = 0.3\n"
      "[[object]]\nname = \"table\"\nkind = \"box\"\nsize = [0.8, 1.2, 0.04]\nxyz = [0.55, -0.3, 0.38]\n"
      "colour = [0.55, 0.38, 0.22]\n"));
  Sim sim;
  std::string err;
  EXPECT_TRUE(sim.init(sc, seed, &err)) << err;
  Capture cap;
  CameraOptions opt;
  opt.mode = CameraOptions::Mode::kLockstep;
  opt.cull = cull;
  cap.init(sim, shipped_cameras(), opt, seed);
  cap.rig.on_period(sim);
  for (int k = 0; k < periods; ++k) {
    const Command c = swing(sc.robot.q0, k);
    sim.step(&c, false);
    cap.rig.on_period(sim);
  }
  cap.rig.flush();
  EXPECT_EQ(cap.rig.stats().frames, cap.rig.stats().ticks);  // lockstep renders every tick
  EXPECT_EQ(cap.rig.stats().dropped, 0u);
  if (stats) *stats = cap.rig.stats();
  return cap.images;
}

TEST(Render, FrustumCullingSkipsDrawsButNotPixels) {
  // The same run drawn with every item by every camera: the same bytes, while the cameras skipped items they
  // could not see (the wrist cameras do not see the left arm, the head camera not the lower torso).
  CameraStats on, off;
  const std::vector<Image> a = lockstep_run(5, 400, true, &on), b = lockstep_run(5, 400, false, &off);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(a[i].rgb == b[i].rgb) << a[i].camera << " cycle " << a[i].cycle;
  EXPECT_EQ(off.culled, 0u);
  EXPECT_EQ(on.draws + on.culled, off.draws);
  EXPECT_GT(on.culled, off.draws / 4) << "drawn " << on.draws << " of " << off.draws;
}

TEST(Render, LockstepFramesAreBitIdenticalForASeedAndCarryTheirCycle) {
  const std::vector<Image> a = lockstep_run(5, 400), b = lockstep_run(5, 400), c = lockstep_run(6, 400);
  ASSERT_EQ(a.size(), 3u * 13u);  // cycles 0, 33, ..., 396; three cameras each
  ASSERT_EQ(a.size(), b.size());
  int differ = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].camera, b[i].camera);
    EXPECT_EQ(a[i].cycle, static_cast<int64_t>(i / 3) * 33);
    EXPECT_EQ(a[i].utime, a[i].cycle * 1000);
    EXPECT_EQ(a[i].rgb.size(), 96u * 96u * 3u);
    EXPECT_TRUE(a[i].rgb == b[i].rgb) << a[i].camera << " cycle " << a[i].cycle;
    differ += a[i].rgb != c[i].rgb;
  }
  EXPECT_GT(differ, static_cast<int>(a.size()) / 2);  // another seed: another flicker (the motion is the same)
}

TEST(Render, AnImageShowsThePhysicsStateOfTheCycleItCarries) {
  // The swing, rendered in line; then the recorded joint positions of cycles 99, 132, 165 rendered again by a
  // fresh emulator built at those positions: its image is the one stamped with that cycle, not a neighbour's.
  const SceneSpec sc = scene_text(robot_scene(""));
  Sim sim;
  std::string err;
  ASSERT_TRUE(sim.init(sc, 0, &err)) << err;
  Capture cap;
  CameraOptions opt;
  opt.only = {"head", "wrist_right"};
  ASSERT_TRUE(cap.init(sim, shipped_cameras(), opt));
  std::map<int64_t, std::vector<double>> q_at;
  cap.rig.on_period(sim);
  for (int k = 0; k < 200; ++k) {
    const Command c = swing(sc.robot.q0, k);
    sim.step(&c, false);
    cap.rig.on_period(sim);
    q_at[sim.cycle()] = test::joints(sim);
  }
  for (int64_t k : {99, 132, 165}) {
    SceneSpec at = sc;
    at.robot.q0 = q_at[k];
    Sim again;
    ASSERT_TRUE(again.init(at, 0, &err)) << err;
    Capture re;
    ASSERT_TRUE(re.init(again, shipped_cameras(), opt));
    re.rig.on_period(again);
    for (const char* cam : {"head", "wrist_right"}) {
      const Image* mine = cap.get(cam, k);
      const Image* before = cap.get(cam, k - 33);
      const Image* after = cap.get(cam, k + 33);
      const Image* truth = re.get(cam, 0);
      ASSERT_TRUE(mine && before && after && truth);
      const double d = mean_abs_diff(*mine, *truth);
      // FK of the read-back angles vs ODE's integrated bodies differ by ~1e-10 m: a few edge pixels at most.
      EXPECT_LT(d, 0.05) << cam << " cycle " << k;
      EXPECT_GT(mean_abs_diff(*before, *truth), 10 * std::max(d, 0.02)) << cam << " cycle " << k;
      EXPECT_GT(mean_abs_diff(*after, *truth), 10 * std::max(d, 0.02)) << cam << " cycle " << k;
    }
  }
}

TEST(Render, TaskTexturesAndColoursLandWhereTheSceneSays) {
  // A white block on an oak table (colour from the material), textured by a task-style 2 x 1 texture on its
  // top face: red on its -x half, blue on its +x half. Its side faces keep the block's colour.
  const SceneSpec sc = scene_text(robot_scene(
      "[[material]]\nname = \"oak\"\ncolour = [0.55, 0.38, 0.22]\n"
      "[[object]]\nname = \"table\"\nkind = \"box\"\nsize = [0.8, 1.2, 0.04]\nxyz = [0.55, -0.1, 0.38]\n"
      "material = \"oak\"\n"
      "[[object]]\nname = \"board\"\nkind = \"box\"\nsize = [0.3, 0.2, 0.3]\nxyz = [0.85, 0.15, 0.55]\n"
      "material = \"oak\"\ncolour = [0.9, 0.9, 0.9]\n"));
  Sim sim;
  std::string err;
  ASSERT_TRUE(sim.init(sc, 0, &err)) << err;
  Capture cap;
  CameraOptions opt;
  opt.only = {"head"};
  opt.width = opt.height = 192;
  ASSERT_TRUE(cap.init(sim, shipped_cameras(), opt));
  ObjectAppearance ink;
  ink.object = sim.object_index("board");
  ink.surface = ObjectAppearance::Surface::kTop;
  ink.width = 2;
  ink.height = 1;
  ink.rgb = {230, 20, 20, 20, 20, 230};
  ObjectAppearance bad = ink;
  bad.rgb.pop_back();  // 5 bytes for 2 x 1 texels: refused and counted
  cap.rig.set_extra_appearance({ink, bad});
  cap.rig.on_period(sim);
  ASSERT_EQ(cap.images.size(), 1u);
  const Image& im = cap.images[0];
  const CameraSpec& c = cap.rig.cameras()[0];
  const Pose T_wo = camera_pose(sim, c);
  auto at = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector2d uv = project(c, T_wo, p);
    return pixel(im, static_cast<int>(uv.x()), static_cast<int>(uv.y()));
  };
  const uint8_t* red = at({0.85 - 0.075, 0.15, 0.70});
  const uint8_t* blue = at({0.85 + 0.075, 0.15, 0.70});
  const uint8_t* side = at({0.85 - 0.15, 0.15, 0.55});  // the board's -x face: towards the head camera
  const uint8_t* table = at({0.4, -0.3, 0.40});
  EXPECT_GT(red[0], red[2] + 60);
  EXPECT_GT(blue[2], blue[0] + 60);
  EXPECT_LT(std::abs(side[0] - side[2]), 12) << "side face textured: " << int(side[0]) << " " << int(side[2]);
  EXPECT_GT(table[0], table[2] + 30);  // oak: red > blue, the material's colour
  EXPECT_EQ(cap.rig.stats().bad_appearance, 1u);
  if (const char* dump = std::getenv("TAO_RENDER_TEST_DUMP")) {
    std::ofstream f(std::string(dump) + "/texture.ppm", std::ios::binary);
    f << "P6\n" << im.width << " " << im.height << "\n255\n";
    f.write(reinterpret_cast<const char*>(im.rgb.data()), static_cast<std::streamsize>(im.rgb.size()));
  }
}

// A one-link URDF (arm_right_link7 on a revolute joint, the default flange) whose link's visual is `geometry`,
// a camera looking straight down at it, and a scene with both: for drawing mesh files against primitives.
std::string mesh_scene(const std::string& dir, const std::string& geometry) {
  std::ofstream(dir + "/cam.toml") << "[[camera]]\nname = \"top\"\nchannel = \"T\"\nframe = \"cam_optical\"\n"
                                      "hfov_deg = 60.0\n";
  std::ofstream(dir + "/one.urdf")
      << "<robot name=\"one\"><link name=\"base_link\"/>"
         "<link name=\"arm_right_link7\"><inertial><mass value=\"1\"/>"
         "<inertia ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>"
         "<visual><origin xyz=\"0.5 0 0.4\" rpy=\"0.2 0.3 0.4\"/><geometry>"
      << geometry
      << "</geometry><material name=\"m\"><color rgba=\"0.8 0.3 0.1 1\"/></material></visual></link>"
         "<link name=\"cam_optical\"/>"
         "<joint name=\"j1\" type=\"revolute\"><parent link=\"base_link\"/><child link=\"arm_right_link7\"/>"
         "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/></joint>"
         "<joint name=\"cam\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"cam_optical\"/>"
         "<origin xyz=\"0.5 0 1.2\" rpy=\"3.141592653589793 0 0\"/></joint></robot>";
  return "[robot]\nurdf = \"" + dir + "/one.urdf\"\n[render]\ncameras = \"" + dir + "/cam.toml\"\n";
}

// A unit cube [-0.5, 0.5]^3: OBJ with normals (quads), and binary STL of [-1, 1]^3 (12 triangles).
std::string cube_obj() {
  return "# cube\nv -0.5 -0.5 -0.5\nv 0.5 -0.5 -0.5\nv 0.5 0.5 -0.5\nv -0.5 0.5 -0.5\n"
         "v -0.5 -0.5 0.5\nv 0.5 -0.5 0.5\nv 0.5 0.5 0.5\nv -0.5 0.5 0.5\n"
         "vn 0 0 -1\nvn 0 0 1\nvn 0 -1 0\nvn 0 1 0\nvn -1 0 0\nvn 1 0 0\ng cube\n"
         "f 1//1 4//1 3//1 2//1\nf 5//2 6//2 7//2 8//2\nf 1//3 2//3 6//3 5//3\nf 4//4 8//4 7//4 3//4\n"
         "f 1//5 5//5 8//5 4//5\nf 2//6 3//6 7//6 6//6\n";
}

std::string cube_stl() {
  const float c[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1}, {-1, -1, 1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, 1}};
  const int faces[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {3, 7, 6, 2}, {0, 4, 7, 3}, {1, 2, 6, 5}};
  std::string s(80, ' ');
  const uint32_t n = 12;
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& f : faces)
    for (const int t : {0, 1}) {
      const int idx[3] = {f[0], f[1 + t], f[2 + t]};
      s.append(12, '\0');  // the stored normal: ignored
      for (int k : idx) s.append(reinterpret_cast<const char*>(c[k]), 12);
      s.append(2, '\0');
    }
  return s;
}

TEST(Render, MeshVisualsDrawLikeThePrimitiveTheyDescribe) {
  const std::string dir = ::testing::TempDir();
  std::ofstream(dir + "/cube.obj") << cube_obj();
  std::ofstream(dir + "/cube.stl", std::ios::binary) << cube_stl();
  std::vector<Image> out;
  for (const std::string& geometry : std::vector<std::string>{"<box size=\"0.2 0.2 0.2\"/>", "<mesh filename=\"cube.obj\" scale=\"0.2 0.2 0.2\"/>",
        "<mesh filename=\"file://" + dir + "/cube.stl\" scale=\"0.1 0.1 0.1\"/>", "<sphere radius=\"0.0001\"/>"}) {
    Sim sim;
    std::string err;
    ASSERT_TRUE(sim.init(scene_text(mesh_scene(dir, geometry)), 0, &err)) << err;
    std::vector<CameraSpec> cams;
    ASSERT_TRUE(load_cameras(cameras_file(sim.scene()), &cams, &err)) << err;
    Capture cap;
    ASSERT_TRUE(cap.init(sim, cams));
    cap.rig.on_period(sim);
    ASSERT_EQ(cap.images.size(), 1u);
    out.push_back(cap.images[0]);
  }
  // The same triangles in the same places: at most a few edge pixels resolve differently.
  EXPECT_LT(mean_abs_diff(out[0], out[1]), 0.3);
  EXPECT_LT(mean_abs_diff(out[0], out[2]), 0.3);
  int cube_pixels = 0;  // and the cube is there: ~25 px across (0.2 m at 0.7 m, fx = 83 px), vs. a speck
  for (size_t i = 0; i < out[0].rgb.size(); i += 3)
    cube_pixels += std::abs(static_cast<int>(out[0].rgb[i]) - static_cast<int>(out[3].rgb[i])) > 40;
  EXPECT_GT(cube_pixels, 400);
}

TEST(Render, UnitPrimitivesAreClosedAndWoundOutward) {
  // Back faces are culled: a face wound inward would vanish. Signed volume (divergence theorem) = the solid's,
  // and every triangle's winding normal agrees with its vertices' normals.
  const double want[] = {1.0, 4.0 / 3.0 * M_PI, M_PI, 0.0};
  for (int p = 0; p < 3; ++p) {
    const render::Mesh m = render::make_primitive(static_cast<render::Primitive>(p));
    double volume = 0;
    for (size_t t = 0; t < m.indices.size(); t += 3) {
      Eigen::Vector3d v[3], n = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        const auto& x = m.vertices[m.indices[t + static_cast<size_t>(k)]];
        v[k] = Eigen::Vector3d(x.p[0], x.p[1], x.p[2]);
        n += Eigen::Vector3d(x.n[0], x.n[1], x.n[2]);
      }
      const Eigen::Vector3d w = (v[1] - v[0]).cross(v[2] - v[0]);
      volume += v[0].dot((v[1]).cross(v[2])) / 6.0;
      if (w.norm() > 1e-9) {
        EXPECT_GT(w.dot(n), 0) << "primitive " << p << " triangle " << t / 3;
      }
    }
    // Inscribed polyhedra (32 slices, 16 stacks) lie below the solids: the cylinder 0.6 %, the sphere 1.6 %. A
    // missing cap or face would take 10 % and more.
    EXPECT_NEAR(volume, want[p], want[p] * 0.025) << "primitive " << p;
  }
}

TEST(Render, MeshFilesAreReadStrictlyAndSurviveMutation) {
  render::Mesh m;
  std::string err;
  ASSERT_TRUE(render::parse_mesh(cube_obj(), "cube.obj", &m, &err)) << err;
  EXPECT_EQ(m.indices.size(), 36u);
  ASSERT_TRUE(render::parse_mesh(cube_stl(), "cube.STL", &m, &err)) << err;
  EXPECT_EQ(m.indices.size(), 36u);
  ASSERT_TRUE(render::parse_mesh("solid c\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                                 "endloop\nendfacet\nendsolid c\n",
                                 "tri.stl", &m, &err))
      << err;
  EXPECT_EQ(m.indices.size(), 3u);
  EXPECT_FALSE(render::parse_mesh("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "bad.obj", &m, &err));
  EXPECT_NE(err.find("line 3"), std::string::npos) << err;
  EXPECT_FALSE(render::parse_mesh("v 0 0 nan\n", "nan.obj", &m, &err));
  EXPECT_FALSE(render::parse_mesh(cube_obj(), "cube.dae", &m, &err));
  EXPECT_NE(err.find(".dae"), std::string::npos) << err;
  EXPECT_FALSE(render::load_mesh("package://g1/meshes/link1.STL", &m, &err));
  EXPECT_NE(err.find("package://"), std::string::npos) << err;
  EXPECT_FALSE(render::parse_mesh(cube_obj(), "big.obj", &m, &err, 5));  // 12 triangles > the limit of 5
  // Seeded mutations of both formats: a clean accept or a refusal with a message, never a crash (ASan build).
  Rng rng(14);
  int refused = 0, accepted = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const bool obj = trial % 2 == 0;
    std::string text = obj ? cube_obj() : cube_stl();
    const int edits = 1 + static_cast<int>(rng.next_u64() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t pos = static_cast<size_t>(rng.next_u64() % text.size());
      switch (rng.next_u64() % 3) {
        case 0: text[pos] = static_cast<char>(rng.next_u64() % 256); break;
        case 1: text.erase(pos, 1 + rng.next_u64() % 8); break;
        default: text.insert(pos, text.substr(pos, 1 + rng.next_u64() % 8)); break;
      }
    }
    err.clear();
    if (render::parse_mesh(text, obj ? "m.obj" : "m.stl", &m, &err)) {
      ++accepted;
      for (uint32_t i : m.indices) ASSERT_LT(i, m.vertices.size());
      for (const auto& v : m.vertices) ASSERT_TRUE(std::isfinite(v.p[0] + v.p[1] + v.p[2] + v.n[0] + v.n[1] + v.n[2]));
    } else {
      EXPECT_FALSE(err.empty());
      ++refused;
    }
  }
  EXPECT_GT(refused, 0);
  EXPECT_GT(accepted, 0);
}

TEST(Render, TheCameraFileIsReadStrictly) {
  const std::vector<CameraSpec> cams = shipped_cameras();
  ASSERT_EQ(cams.size(), 3u);
  EXPECT_EQ(cams[0].name, "head");
  EXPECT_EQ(cams[1].channel, "TAO_CAMERA_WRIST_RIGHT");
  EXPECT_EQ(cams[2].frame, "left_wrist_camera_optical_frame");
  EXPECT_EQ(cams[0].width, 96);
  EXPECT_NEAR(cams[1].fx, 48.0 / std::tan(45.0 * M_PI / 180.0), 1e-9);
  EXPECT_DOUBLE_EQ(cams[1].cx, 48.0);
  CameraSpec c = cams[1];
  c.resize(192, 48);
  EXPECT_DOUBLE_EQ(c.fx, 2 * cams[1].fx);
  EXPECT_DOUBLE_EQ(c.fy, 0.5 * cams[1].fy);
  EXPECT_DOUBLE_EQ(c.cy, 24.0);
  const std::string ok = "[[camera]]\nname = \"a\"\nchannel = \"A\"\nframe = \"f\"\n";
  std::vector<CameraSpec> out;
  std::string err;
  const std::pair<std::string, std::string> bad[] = {
      {ok + "hfov_deg = 60.0\nfov = 3\n", "camera[0].fov: unknown key"},
      {ok + "hfov_deg = 60.0\nfx = 50.0\n", "camera[0].hfov_deg"},
      {ok, "camera[0].hfov_deg: missing"},
      {ok + "hfov_deg = 190.0\n", "camera[0].hfov_deg"},
      {ok + "hfov_deg = 60.0\nwidth = 0\n", "camera[0].width"},
      {ok + "hfov_deg = 60.0\nnear = 2.0\nfar = 1.0\n", "camera[0].near"},
      {"[[camera]]\nchannel = \"A\"\nframe = \"f\"\nhfov_deg = 60.0\n", "camera[0].name: missing"},
      {ok + "hfov_deg = 60.0\n" + ok + "hfov_deg = 60.0\n", "duplicate camera 'a'"},
      {"[camera]\nname = \"a\"\n", "camera: expected [[camera]]"},
  };
  for (const auto& [text, want] : bad) {
    EXPECT_FALSE(load_cameras_text(text, "cams.toml", &out, &err)) << text;
    EXPECT_NE(err.find(want), std::string::npos) << err;
  }
}

TEST(Render, TheScenesVisualFieldsAreReadStrictly) {
  const SceneSpec sc = scene_text(
      "[render]\nbackground = [0.1, 0.2, 0.3]\nfloor = false\n"
      "[[light]]\nkind = \"point\"\nxyz = [1.0, 0.0, 2.0]\nflicker_hz = [2.0, 5.0]\nflicker_depth = 0.5\n"
      "[[material]]\nname = \"felt\"\ncolour = [0.1, 0.1, 0.9]\n"
      "[[object]]\nname = \"b\"\nkind = \"box\"\nsize = [1, 1, 1]\ncolour = [1.0, 0.5, 0.0]\n");
  EXPECT_FALSE(sc.render.floor);
  EXPECT_DOUBLE_EQ(sc.render.background.z(), 0.3);
  ASSERT_EQ(sc.render.lights.size(), 1u);
  EXPECT_TRUE(sc.render.lights[0].point);
  EXPECT_DOUBLE_EQ(sc.render.lights[0].flicker_hz[1], 5.0);
  EXPECT_DOUBLE_EQ(sc.render.lights[0].flicker_depth[0], 0.5);
  EXPECT_DOUBLE_EQ(sc.render.lights[0].flicker_depth[1], 0.5);
  EXPECT_DOUBLE_EQ(sc.render.material_colour.at("felt").z(), 0.9);
  EXPECT_DOUBLE_EQ(sc.objects[0].colour.y(), 0.5);
  const std::pair<std::string, std::string> bad[] = {
      {"[render]\nflor = true\n", "render.flor: unknown key"},
      {"[[light]]\nflicker_depth = 1.5\n", "light[0].flicker_depth"},
      {"[[light]]\nflicker_hz = [5.0, 2.0]\n", "lo > hi"},
      {"[[light]]\ndirection = [0, 0, 0]\n", "light[0].direction"},
      {"[[light]]\n[[light]]\n[[light]]\n[[light]]\n[[light]]\n", "at most 4"},
      {"[[object]]\nname = \"b\"\nkind = \"box\"\nsize = [1, 1, 1]\ncolour = [2, 0, 0]\n", "object[0].colour"},
  };
  for (const auto& [text, want] : bad) {
    SceneSpec out;
    std::string err;
    EXPECT_FALSE(load_scene_text(text, "s.toml", &out, &err)) << text;
    EXPECT_NE(err.find(want), std::string::npos) << err;
  }
}

TEST(Render, ARealTimeRigNeverWaitsForItsRenderer) {
  // The renderer is stuck (its sink blocks) while the 1 kHz side keeps stepping: on_period() must return every
  // time, the snapshots it could not hand over counted as dropped; once released, the newest frame comes out.
  const SceneSpec sc = scene_text(robot_scene(""));
  Sim sim;
  std::string err;
  ASSERT_TRUE(sim.init(sc, 0, &err)) << err;
  CameraRig rig;
  CameraOptions opt;
  opt.mode = CameraOptions::Mode::kRealtime;
  opt.only = {"wrist_right"};
  ASSERT_TRUE(rig.init(sim, shipped_cameras(), opt, 0, &err)) << err;
  std::mutex m;
  std::condition_variable cv;
  bool release = false;
  std::vector<int64_t> delivered;
  rig.set_sink([&](const Image& im) {
    std::unique_lock<std::mutex> l(m);
    cv.wait(l, [&] { return release; });
    delivered.push_back(im.cycle);
  });
  const Command hold = test::hold_at(sc.robot.q0);
  auto physics = std::async(std::launch::async, [&] {
    rig.on_period(sim);
    for (int k = 0; k < 700; ++k) {
      sim.step(&hold, false);
      rig.on_period(sim);
    }
  });
  const bool finished = physics.wait_for(std::chrono::seconds(120)) == std::future_status::ready;
  {
    std::lock_guard<std::mutex> l(m);
    release = true;
  }
  cv.notify_all();
  ASSERT_TRUE(finished) << "on_period() waited for the renderer";
  physics.get();
  rig.flush();
  const CameraStats s = rig.stats();
  EXPECT_EQ(s.ticks, 22u);  // cycles 0, 33, ..., 693
  EXPECT_GE(s.dropped, 19u);  // at most the first frame (stuck in the sink) and one in the mailbox got through
  EXPECT_EQ(s.frames + s.dropped, s.ticks);
  ASSERT_FALSE(delivered.empty());
  EXPECT_EQ(delivered.back(), 693);  // the newest snapshot replaced the older ones
}

}  // namespace
}  // namespace tao::sim
