// contact.hpp — contact from physical parameters.
//
// A contact of stiffness k [N/m] and damping c [N s/m] is the spring-damper F = k d + c d' on the
// penetration d. ODE's soft contact reproduces it exactly for a step h when (ODE manual, "Soft ERP and CFM")
//     ERP = h k / (h k + c),      CFM = 1 / (h k + c).
// In static equilibrium under a load F the surface therefore sinks d = F / k.
// k and c are per contact *patch*: when ODE reports n contact points for one pair of geoms, each point gets
// k/n and c/n, so a flat face pressed evenly sinks F/k however many corners ODE found.
// Two materials in contact act in series: k = 1 / (1/k1 + 1/k2), c = 1 / (1/c1 + 1/c2).
// Friction: Coulomb, ODE's friction pyramid (dContactApprox1) with mu from the pair table, or the geometric
// mean of the two materials' mu when the pair is not listed.
//
// Contacts (below) is the rest of contact handling, one physics step at a time: detection, the robot patch
// merge and its shear spring, contact joints or their rows unbounded, the bound check, the forces read back
// (sim_ode/README.md, "Contact" and "Solver").
#pragma once
#include <ode/ode.h>

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace tao::sim {

class Model;
struct ObjectState;

struct Material {
  std::string name;
  double stiffness = 1e6;  // [N/m]
  double damping = 2e3;    // [N s/m]
  double mu = 0.5;         // Coulomb friction coefficient [-]
};

struct MaterialPair {
  std::string a, b;
  double mu = 0.5;  // [-]
};

struct ContactParams {
  double erp = 0.2;  // [-]
  double cfm = 0.0;  // [m/N] (ODE units: constraint violation per unit force, scaled by 1/h)
  double mu = 0.5;   // [-]
};

// ERP/CFM of a spring-damper contact for physics step h [s].
ContactParams contact_from_spring(double k_N_m, double c_Ns_m, double h_s);

class MaterialTable {
 public:
  // Index of a material by name, -1 if unknown.
  int find(const std::string& name) const;
  int add(const Material& m);
  void add_pair(const MaterialPair& p) { pairs_.push_back(p); }
  const Material& at(int i) const { return materials_[static_cast<size_t>(i)]; }
  size_t size() const { return materials_.size(); }
  // Series stiffness/damping and the pair's friction, per contact patch.
  void pair(int a, int b, double* k, double* c, double* mu) const;

 private:
  std::vector<Material> materials_;
  std::vector<MaterialPair> pairs_;
};

// One contact point of the last physics step, read-only (Contacts::point): what a task's process model reads
// (which geoms touch where, how deep, with what force). Robot patch contacts are the merged point (contact.hpp).
struct ContactPoint {
  dGeomID g1 = nullptr, g2 = nullptr;  // g1 is the side with a body; `force` acts on it
  int object1 = -1, object2 = -1;      // the geoms' scene objects, -1 = the robot (or its tool)
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();     // world [m]
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // ODE's contact normal, world, unit
  double depth = 0.0;                  // penetration [m]
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // on g1's side [N], world, last solve
};

// Collide bits: the robot's geoms are never tested against each other (adjacent links overlap by design).
constexpr unsigned long kCategoryRobot = 1ul;
constexpr unsigned long kCategoryEnv = 2ul;

// The data of every collision geom (dGeomSetData): which scene object it is part of and its material.
struct GeomTag {
  int object = -1;   // index of the scene object, -1: the robot (and its tool)
  int material = 0;  // index into the MaterialTable
};

// The contacts of the physics step being solved. Per step: begin_step(), collide() the space pairs that can
// touch (ODE's broadphase order: deterministic for simple spaces), create_joints(), solve, check() (redo the
// solve with the contact joints if a free row left its bounds), update_anchors(), read forces, clear_joints().
//   - A pair with the robot on one side (robot_patch): its n points merged into one at the depth-weighted
//     centroid with the mean depth and the pair's full k, c, and a tangential spring-damper (k_t = 0.4 k) on the
//     tool point's displacement from a stick anchor that slides on a slip. Other pairs: k/n, c/n per point.
//   - Free rows: a contact that pressed and stuck in the last step is solved as its three rows unbounded (ODE
//     distance constraints with the contact joint's Jacobian, rhs and CFM), so the direct solver factorizes
//     instead of pivoting; check() finds a pulling or slipping one, which then runs as a contact joint until it
//     sticks again.
class Contacts {
 public:
  // world: where the joints go, in `group` (owned by the caller); materials: the scene's table; joint_cfm: the
  // world's CFM (free friction rows use it, as ODE's contact joint does); h_s: the physics step [s].
  void init(dWorldID world, dJointGroupID group, const MaterialTable* materials, bool robot_patch, double joint_cfm,
            double h_s);

  void begin_step() { recs_.clear(); }
  void collide(dSpaceID a, dSpaceID b);  // every pair of a geom in a and one in b
  void collide(dSpaceID s);              // every pair within s
  void bound_all() { free_ = false; }    // this step with the contact joints (iterative solver, fallback)
  void create_joints();                  // this step's contacts -> contact joints, or their rows unbounded
  bool check();                          // after a solve: did a free row leave its bounds? (then: redo)
  void update_anchors();                 // after the final solve: slide the anchors of slipping rows
  void clear_joints() { dJointGroupEmpty(group_); }

  size_t size() const { return recs_.size(); }  // contact points of the step
  uint64_t dropped_total() const { return dropped_; }  // points beyond the step's capacity (512), never solved
  Eigen::Vector3d force(size_t i) const;       // on contact i's side a (the one with a body) [N], world, last solve
  ContactPoint point(size_t i) const;          // contact i of the last physics step (i < size())
  // The contact force on the tool's geoms [N] and its moment about the world origin [Nm], world frame.
  void tool_wrench(const Model& model, Eigen::Vector3d* f_w, Eigen::Vector3d* m_w) const;
  // Into each object's state: contact flags (or-ed), the total contact force and the deepest penetration.
  void add_to(std::vector<ObjectState>* objects) const;

 private:
  struct Rec {
    dJointID joint;
    int obj_a, obj_b;  // geom tags' objects; a is the side with a body (f1 acts on it)
    double depth;
    dContact ct;        // the contact joint's parameters (bounded rows); a redone step re-creates from it
    dBodyID b1, b2;
    int n_joints;       // 1 contact joint, or 1 (frictionless) / 3 free rows
    int anchor = -1;    // index into anchors_: a robot patch contact with a tangential spring (shear), or -1
    double disp_t[2] = {0, 0};   // tool point - pad anchor along the two friction directions [m]
    double erp_t = 0, cfm_t = 0; // the shear spring-damper's ERP/CFM
  };
  // Stick anchor of a robot patch contact (one per geom pair while it touches): the material points of the
  // tool (body 1 frame) and of the surface (body 2 frame, or world) that stick together; slides on a slip.
  struct Anchor {
    dGeomID g1, g2;
    dBodyID b1, b2;
    Eigen::Vector3d p1, p2;  // body-local (p2: world if b2 is null)
    bool seen;
  };
  static void near_callback(void* data, dGeomID g1, dGeomID g2);
  void collide_pair(dGeomID g1, dGeomID g2);
  void attach_anchor(dGeomID g1, dGeomID g2, double k, double c, Rec* r);

  dWorldID world_ = nullptr;
  dJointGroupID group_ = nullptr;
  const MaterialTable* materials_ = nullptr;
  bool robot_patch_ = true;
  double joint_cfm_ = 0.0;
  double h_ = 1e-3;
  bool free_ = true;  // contact rows unbounded this step (see check)
  std::vector<Rec> recs_;
  std::vector<dJointFeedback> feedback_;  // pool, kRowsPerContact per contact of a step
  std::vector<Anchor> anchors_;
  uint64_t dropped_ = 0;
};

}  // namespace tao::sim
