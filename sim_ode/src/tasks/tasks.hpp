// tasks.hpp — one factory per task file of this folder (registered by name in task.cpp).
#pragma once
#include <memory>

#include "tao/sim/task.hpp"

namespace tao::sim {

std::unique_ptr<Task> make_pump_task();  // pump.cpp: Pressing Pump Head
std::unique_ptr<Task> make_wipe_task();  // wipe.cpp: Wiping Whiteboard Marks
std::unique_ptr<Task> make_peel_task();  // peel.cpp: Peeling Cucumber
std::unique_ptr<Task> make_cut_task();   // cut.cpp: Cutting Cucumber
std::unique_ptr<Task> make_blind_box_task();  // blind_box.cpp: Blind Box Sorting

// Helpers the task files share.
inline Eigen::Vector3d vec3(const dReal* v) { return Eigen::Vector3d(v[0], v[1], v[2]); }
// The tool's first box geom: the eraser's block, the peeler's blade frame, the knife's blade (nullptr: none).
dGeomID tool_box_geom(const Model& model);
// The point of box geom g farthest along direction d (world): a corner, an edge's or a face's middle.
Eigen::Vector3d box_support(dGeomID g, const Eigen::Vector3d& d);

}  // namespace tao::sim
