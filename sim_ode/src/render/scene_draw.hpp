// scene_draw.hpp — what the cameras draw, taken from the Sim on the physics thread (a Frame, frame.hpp):
//   the robot: every link's URDF visuals at the link's pose now (Model::link_pose), in the URDF material's
//              colour; a link without visuals shows its collision shapes in render.default_colour;
//   the scene: every geom of the scene's collision space at its ODE pose (boxes, spheres, cylinders, capsules,
//              planes as a 20 m square), in its object's colour (object colour, else its material's colour,
//              else render.default_colour); geoms of another class (trimesh, ray, heightfield) are counted;
//   the task:  Task::appearance()'s textures on the surfaces they name (task.hpp ObjectAppearance);
//   the floor: a quad at render.floor_z (visual only), the lights at t = cycle dt, the cameras' poses.
// The robot's part is fixed at init (which links, meshes, colours); per frame only poses are read, so a
// snapshot is a few microseconds and allocates nothing once the frame's vectors have grown.
#pragma once
#include <string>
#include <vector>

#include "frame.hpp"
#include "lights.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim::render {

class SceneBuilder {
 public:
  // `camera_frames`: the URDF links whose poses each frame carries (the cameras' optical frames).
  bool init(const Sim& sim, const std::vector<std::string>& camera_frames, uint64_t seed, std::string* err);
  // Mesh files the robot's visuals use; mesh file i is renderer mesh Primitive::kCount + i.
  const std::vector<std::string>& mesh_files() const { return mesh_files_; }
  // The snapshot of sim's current state (cycle, utime = cycle dt); `extra`: textures on top of the task's.
  void build(const Sim& sim, const std::vector<ObjectAppearance>& extra, Frame* out);
  uint64_t bad_appearance() const { return bad_appearance_; }
  uint64_t skipped_geoms() const { return skipped_geoms_; }

 private:
  struct LinkVisual {
    int link = -1;
    int mesh = 0;
    Eigen::Affine3d T_link_mesh = Eigen::Affine3d::Identity();  // the unit mesh to the visual, scale included
    float colour[3] = {0, 0, 0};
  };
  void add(const Eigen::Affine3d& T_world_mesh, int mesh, const float colour[3], Frame* out) const;
  void add_geom(const Sim& sim, dGeomID g, Frame* out);
  void apply(const Sim& sim, const ObjectAppearance& a, Frame* out);

  std::vector<LinkVisual> robot_;
  std::vector<int> camera_links_;
  std::vector<std::string> mesh_files_;
  std::vector<Light> lights_;
  std::vector<ObjectAppearance> task_looks_;
  std::vector<std::pair<int, dGeomID>> item_owner_;  // per frame item: scene object (-1: robot/floor) and geom
  uint64_t bad_appearance_ = 0, skipped_geoms_ = 0;
};

}  // namespace tao::sim::render
