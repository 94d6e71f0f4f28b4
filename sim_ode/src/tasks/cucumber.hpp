// cucumber.hpp — the cucumber of Peeling Cucumber (peel.cpp) and Cutting Cucumber (cut.cpp): a cylinder lying on
// a board, built by its task (scene kind "cucumber": size = [radius, length, 0], the pose's z is its axis), its
// geometry in the frames the two process models use, and its skin as a texture in the layout of the cameras'
// appearance hook (CONTRACTS.md section 8: a cylinder's side, columns around the axis from the object frame's
// +x counter-clockwise over 2 pi, rows along +z from -length/2).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "tao/sim/task.hpp"

namespace tao::sim {

struct SkinTexture;

// Set an outcome's status, code, reason and finality at once (the peel's and the cut's decisions).
void decide(TaskOutcome* out, TaskOutcome::Status status, const char* code, const std::string& reason, bool final);

struct Cucumber {
  int index = -1;  // its scene object
  std::string name;
  Pose pose = Pose::Identity();  // centre; z = the axis (world)
  double radius = 0.0, length = 0.0;  // [m]
  dGeomID geom = nullptr;

  // Build the static cylinder of `spec` at `pose` as scene object `index` for task `task` (messages name it).
  // robot_passes: the cylinder is in kCategoryTask (contact.hpp), so that robot geoms that drop that bit from
  // their collide bits (a knife's blade) pass through it.
  bool build(int object, const ObjectSpec& spec, const Pose& at, ObjectBuilder* b, bool robot_passes, const char* task,
             std::string* err);

  Eigen::Vector3d centre() const { return pose.translation(); }
  Eigen::Vector3d axis() const { return pose.linear().col(2); }
  // The unit vector perpendicular to the axis that points most upward (world +z without its axial part).
  Eigen::Vector3d up() const;
  double axial(const Eigen::Vector3d& p) const { return (p - centre()).dot(axis()); }  // [m] from the centre
  // Outward unit normal of the side surface at (or radially outside of) p.
  Eigen::Vector3d radial(const Eigen::Vector3d& p) const;
  // Angle of p around the axis, atan2(y, x) in the object frame, in [0, 2 pi) [rad]: the texture's column.
  double angle(const Eigen::Vector3d& p) const;
  // Texture t on the cylinder's side, for the cameras (Task::appearance).
  void appearance(const SkinTexture& t, std::vector<ObjectAppearance>* out) const;
};

// The side surface as an rgb8 texture of w x h texels (row-major, row 0 = the -length/2 end), every texel the
// skin colour; tasks then paint what they removed (paint()).
struct SkinTexture {
  int w = 0, h = 0;
  std::vector<uint8_t> rgb;
  void reset(int width, int height, const double skin_rgb[3]);
  // Texels with angle in [a0, a1] (rad, may wrap) and axial position in [s0, s1] (m from the centre of a
  // cucumber of `length`) take colour c.
  void paint(double a0, double a1, double s0, double s1, double length, const double c[3]);
  void set(int col, int row, const double c[3]);
};

}  // namespace tao::sim
