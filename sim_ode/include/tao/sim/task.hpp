// task.hpp — a task of the paper (Table III) in the emulator: the process model a rigid-body world lacks (today
// the soap pump's spring head; issue 15 adds peel strips, ink wiped off a board, a cut, cans sorted into bins)
// and its success criterion. The outcome is the emulator's, computed from its physics: never the policy's or
// the harness's (ARCHITECTURE.md, "The learning loop"). The scene file selects the task ([task] name); each
// task is one file, sim_ode/src/tasks/<name>.cpp, registered in src/tasks/task.cpp.
//
// The Sim (sim.hpp) calls a task, in this order:
//   load/init   configure()      the scene's [task] table: the task's own parameters ([task.params]), checked
//                                (load_scene calls it too, so a bad parameter is an error of the scene file)
//   init        build_object()   for every scene object of a kind the Sim does not build itself (ObjectKind::kPump),
//                                in scene order: ODE's body and geom order, and with it the trajectory, are the
//                                scene file's
//               begin()          the world is built: find the task's objects among the scene's (by name), set up
//                                the process state (cycle 0's truth shows it)
//   each physics step, before the solve (a redone step again: sim.hpp)
//               apply_forces()   the process model's force elements (ODE clears forces every step)
//   each control period, after the physics
//               update()         advance the process state from the period's physics (poses, contact forces,
//                                the contact points: Sim::contacts()); decides contact() (c_t)
//               truth()          the task's fields of the objects' ground truth (sim_truth_t)
//               evaluate()       the success criterion on that state -> outcome() (skipped when the physics
//                                diverged: that period is a failure of the emulator, not of the task)
//   at the episode's duration limit
//               finish()         decide what is still pending (e.g. "not pressed far enough")
//   each rendered camera frame (the cameras' snapshot of the state, on the physics thread: keep it cheap)
//               appearance()     textures that show the process state (ink left on a board, a peel strip, a cut)
// outcome() is data: each change of its status is an episode event (SUCCESS / FAILURE with `reason`), and a
// `final` outcome ends the episode where the scene says episode.end_on_outcome.
#pragma once
#include <ode/ode.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tao/sim/contact.hpp"
#include "tao/sim/model.hpp"
#include "tao/sim/scene.hpp"

namespace tao::sim {

class Sim;
struct ObjectState;

struct TaskOutcome {
  enum class Status { kPending = 0, kSuccess = 1, kFailure = 2 };
  Status status = Status::kPending;
  bool final = false;      // can no longer change: the episode may end here (episode.end_on_outcome)
  std::string code;        // short name of the result for tables: "dispensed", "too_hard"; "" while pending
  std::string reason;      // the latest status change, for people: "pump: dispensed (travel 10.2 mm)"
  std::string criterion;   // what `value` measures, with its unit: "head travel [m]"
  double value = 0.0;      // the criterion's measured value (pump: the deepest travel so far, or the force that failed it)
  double threshold = 0.0;  // the value the criterion compares it with, same unit
};

// What build_object() builds an object with: the world, the scene's collision space, and place(), which poses a
// geom (and its body) and makes it part of this object for the contacts (its index and material).
class ObjectBuilder {
 public:
  ObjectBuilder(dWorldID world, dSpaceID space, GeomTag* tag) : world_(world), space_(space), tag_(tag) {}
  dWorldID world() const { return world_; }
  dSpaceID space() const { return space_; }
  // Geom g (with body b, or static if b is null) at T_world_obj, tagged as this object's.
  void place(dGeomID g, dBodyID b, const Pose& T_world_obj) const;

  dBodyID body = nullptr;  // out: the object's moving body (its truth pose and velocity, pushes), if any
  dGeomID geom = nullptr;  // out: its main geom

 private:
  dWorldID world_;
  dSpaceID space_;
  GeomTag* tag_;  // ODE keeps it as the geoms' data
};

// Strict reads of a task's [task.params] (TaskSpec::params): each key read at most once, with its range; done()
// fails on a key no read asked for. Messages: "task.params.<key>: <problem>".
class TaskParams {
 public:
  TaskParams(const TaskSpec& spec, std::string* err) : spec_(spec), err_(err) {}
  // An optional number in [lo, hi] (absent: *out keeps its default).
  bool number(const char* key, double* out, double lo, double hi);
  // An optional array of exactly n numbers, each in [lo, hi].
  bool numbers(const char* key, size_t n, double* out, double lo, double hi);
  // An optional array of rows of `cols` numbers (flattened into *out, row-major).
  bool rows(const char* key, size_t cols, std::vector<double>* out);
  bool text(const char* key, std::string* out);
  bool done();  // false with a message if a key was not read (unknown) or a read failed
 private:
  const TaskParam* get(const char* key);
  bool fail(const std::string& key, const std::string& what);
  const TaskSpec& spec_;
  std::string* err_;
  std::vector<std::string> read_;
  bool ok_ = true;
};

// A task's per-frame look of one of its objects (CONTRACTS.md section 8): a small RGB texture the cameras map
// onto a surface of the object, refreshed every rendered frame (sim_ode/README.md "Cameras"). Texel (col, row) =
// rgb[3 * (row * width + col)], row 0 first; where it lands (object frame, box of full lengths sx, sy, sz;
// cylinder of radius r and length L along z, ODE's):
//   kTop / kBottom  box: the +z / -z face, col along +x from -sx/2, row along +y from -sy/2;
//                   cylinder: the cap at z = +L/2 / -L/2, col along +x from -r, row along +y from -r
//   kSide           cylinder: the lateral surface, col around the axis (angle atan2(y, x) from 0 at +x, counter-
//                   clockwise seen from +z, over 2 pi), row along +z from -L/2; box: each of the four side faces
//                   (the +-x faces: col along y, row along z; the +-y faces: col along x, row along z)
//   kAll            every face as above (a 1 x 1 texture: a colour for the whole geom)
// Sizes are the geom's (ODE's) own; filtering is nearest-texel, so each texel is a sharp cell of the surface.
struct ObjectAppearance {
  enum class Surface { kTop = 1, kBottom = 2, kSide = 3, kAll = 4 };
  int object = -1;                 // scene object index (Sim::object_index)
  dGeomID geom = nullptr;          // which of the object's geoms; nullptr: every geom of the object
  Surface surface = Surface::kTop;
  int width = 0, height = 0;       // texels, 1..1024 each
  std::vector<uint8_t> rgb;        // width * height * 3 bytes: R G B, row-major, row 0 first
};

class Task {
 public:
  virtual ~Task() = default;
  virtual const char* name() const = 0;

  // The scene's [task] table (its params, already through the scene's variant): false with a message
  // ("task.params.<key>: ...") on a parameter the task does not know or a bad value. Default: no parameters.
  virtual bool configure(const TaskSpec& spec, std::string* err) {
    TaskParams p(spec, err);
    return p.done();
  }

  // Build scene object `index` (its spec; `pose` = the spec's pose after the scene's pose noise). False with a
  // message for an object the task cannot run (a kind it does not know, one object too many).
  virtual bool build_object(int index, const ObjectSpec& spec, const Pose& pose, ObjectBuilder* b, std::string* err) = 0;
  // The world is built (sim.objects(), sim.scene()): false with a message if the scene lacks what the task needs.
  virtual bool begin(const Sim& sim, std::string* err) {
    (void)sim;
    (void)err;
    return true;
  }
  // Each physics step: add the process model's forces and torques (dBodyAddForce, dJointAdd*).
  virtual void apply_forces(const Sim& sim) { (void)sim; }
  // Each control period, after the physics: the process state from sim's state (objects(), model(), time_s()).
  virtual void update(const Sim& sim) = 0;
  // The task's ground-truth fields of the objects' states (index = scene object).
  virtual void truth(std::vector<ObjectState>* objects) const { (void)objects; }
  // The success criterion on the state update() left: set outcome_.
  virtual void evaluate() = 0;
  // The episode reached its duration limit: settle a pending outcome (default: it stays pending).
  virtual void finish() {}
  // Each rendered frame: append the looks of the process state (default: none; static looks are scene data,
  // `colour` on objects and materials). Called on the physics thread between periods, never during a step.
  virtual void appearance(std::vector<ObjectAppearance>* out) const { (void)out; }

  const TaskOutcome& outcome() const { return outcome_; }
  // c_t: the task-relevant contact of the last period (pad on the pump head, eraser on the board, ...), as
  // update() decided it from the period's contacts. Ground truth (sim_truth_t.task_contact), never an input of
  // the policy.
  bool contact() const { return contact_; }

 protected:
  TaskOutcome outcome_;
  bool contact_ = false;
};

// The task of this name (nullptr if there is none) and the names there are.
std::unique_ptr<Task> make_task(const std::string& name);
const std::vector<const char*>& task_names();

}  // namespace tao::sim
