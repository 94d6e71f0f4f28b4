// blind_box.cpp — Blind Box Sorting (paper Table III): visually identical cans of two masses, sorted into two bins
// by weight with the G1's gripper. The only cue that tells a full can from an empty one is the wrist force after
// the lift (the weight reaches the F/T sensor through the grasp: gripper.hpp); geometry and colour are the same.
//
// Objects (built here, the task's kinds): a can (kind "can": a free cylinder, size = radius, height [m]) of mass
// mass_full or mass_empty, decided per can by its entry of `fill` (full when fill >= 0.5: the ID randomisation
// draws it uniformly from [0, 1], so full or empty with probability 1/2 from the seed); two bins (kind "bin": an
// open box, size = its outer lengths [m], a floor and four walls of thickness `wall`, static on the table), named
// by bin_full and bin_empty.
// A can is *in* a bin when its centre lies inside the bin's inner footprint (bin frame, x and y) and below the
// walls' top plus half the can's height (its lower half within the walls). It *rests* when its speed stays under
// rest_speed for rest_s, not held by the grasp and not touched by the robot.
// Outcome: success "sorted" once every can rests in the bin for its mass (final). Failures, final at once: a can
// rests in the other bin ("wrong_bin"); a can that was lifted (raised lift_height above where it stood, held)
// touches anything but a bin without being held, rests outside the bins, or falls below fall_z ("dropped"); at the
// duration limit a can that never reached a bin ("not_sorted"). Criterion: the fraction of cans resting in the bin
// for their mass [-], threshold 1. c_t: the robot (its fingers) touches a can.
// OOD (flickering light) is a camera-side perturbation: the scene's [[task.ood]] sets its key light's flicker
// ([[light]] flicker_hz, flicker_depth; the renderer's lights.hpp), nothing of the physics (sim_ode/README.md
// "Blind box").
#include <cmath>
#include <sstream>

#include "tao/sim/sim.hpp"
#include "tasks.hpp"

namespace tao::sim {

namespace {

struct BlindBoxParams {
  double mass_empty = 0.05;   // [kg] an empty can (the tin)
  double mass_full = 0.40;    // [kg] a full one (tin + 360 g of porridge)
  std::vector<double> fill{1.0};  // per can, scene order: full when >= 0.5 [-]
  std::string bin_full = "bin_full", bin_empty = "bin_empty";
  double wall = 0.008;        // bin wall and floor thickness [m]
  double lift_height = 0.02;  // a can raised this far above its start while held counts as lifted [m]
  double rest_speed = 0.02;   // [m/s]
  double rest_s = 0.3;        // [s]
  double fall_z = 0.0;        // a can below this (world z) fell off the table [m]
};

class BlindBoxTask final : public Task {
 public:
  BlindBoxTask() {
    outcome_.criterion = "cans in the bin for their mass [-]";
    outcome_.threshold = 1.0;
  }
  const char* name() const override { return "blind_box"; }

  bool configure(const TaskSpec& spec, std::string* err) override {
    TaskParams r(spec, err);
    r.number("mass_empty", &p_.mass_empty, 1e-3, 10.0);
    r.number("mass_full", &p_.mass_full, 1e-3, 10.0);
    if (const auto it = spec.params.find("fill"); it != spec.params.end() && !it->second.is_text)
      p_.fill.assign(it->second.values.size(), 0.0);
    r.numbers("fill", p_.fill.size(), p_.fill.data(), 0.0, 1.0);
    r.text("bin_full", &p_.bin_full);
    r.text("bin_empty", &p_.bin_empty);
    r.number("wall", &p_.wall, 1e-4, 0.1);
    r.number("lift_height", &p_.lift_height, 1e-3, 1.0);
    r.number("rest_speed", &p_.rest_speed, 1e-4, 1.0);
    r.number("rest_s", &p_.rest_s, 0.0, 10.0);
    r.number("fall_z", &p_.fall_z, -10.0, 10.0);
    if (!r.done()) return false;
    if (!(p_.mass_full > p_.mass_empty)) {
      if (err) *err = "task.params.mass_full: must be heavier than mass_empty (the cans are sorted by it)";
      return false;
    }
    return true;
  }

  bool build_object(int index, const ObjectSpec& spec, const Pose& pose, ObjectBuilder* b, std::string* err) override {
    if (spec.kind == ObjectKind::kCan) {
      if (cans_.size() >= p_.fill.size()) {
        if (err) *err = "object '" + spec.name + "': task.params.fill has " + std::to_string(p_.fill.size()) +
                        " entries, one per can";
        return false;
      }
      Can c;
      c.index = index;
      c.name = spec.name;
      c.full = p_.fill[cans_.size()] >= 0.5;
      c.mass = c.full ? p_.mass_full : p_.mass_empty;
      c.radius = spec.size.x();
      c.height = spec.size.y();
      b->geom = dCreateCylinder(b->space(), c.radius, c.height);
      b->body = dBodyCreate(b->world());
      dMass m;
      dMassSetCylinderTotal(&m, c.mass, 3, c.radius, c.height);  // uniform: the porridge fills the can
      dBodySetMass(b->body, &m);
      b->place(b->geom, b->body, pose);
      cans_.push_back(c);
      return true;
    }
    if (spec.kind == ObjectKind::kBin) {
      // An open box: the floor and four walls, static, all of this object (their contacts are the bin's).
      const Eigen::Vector3d s = spec.size;
      const double t = p_.wall;
      if (!(s.x() > 2 * t && s.y() > 2 * t && s.z() > t)) {
        if (err) *err = "object '" + spec.name + "': a bin must be larger than its walls (task.params.wall)";
        return false;
      }
      const double parts[5][6] = {{0, 0, -0.5 * (s.z() - t), s.x(), s.y(), t},
                                  {0.5 * (s.x() - t), 0, 0, t, s.y(), s.z()},
                                  {-0.5 * (s.x() - t), 0, 0, t, s.y(), s.z()},
                                  {0, 0.5 * (s.y() - t), 0, s.x() - 2 * t, t, s.z()},
                                  {0, -0.5 * (s.y() - t), 0, s.x() - 2 * t, t, s.z()}};
      for (const auto& q : parts) {
        const dGeomID g = dCreateBox(b->space(), q[3], q[4], q[5]);
        Pose T = pose;
        T.translate(Eigen::Vector3d(q[0], q[1], q[2]));
        b->place(g, nullptr, T);
        if (!b->geom) b->geom = g;  // the floor
      }
      bins_.push_back(Bin{index, spec.name, pose, Eigen::Vector2d(0.5 * s.x() - t, 0.5 * s.y() - t), pose.translation().z() + 0.5 * s.z()});
      return true;
    }
    if (err) *err = "object '" + spec.name + "': the blind_box task builds cans and bins only";
    return false;
  }

  bool begin(const Sim& sim, std::string* err) override {
    auto find_bin = [&](const std::string& name) {
      for (size_t i = 0; i < bins_.size(); ++i)
        if (bins_[i].name == name) return static_cast<int>(i);
      return -1;
    };
    bin_full_ = find_bin(p_.bin_full);
    bin_empty_ = find_bin(p_.bin_empty);
    if (cans_.empty() || bin_full_ < 0 || bin_empty_ < 0 || bin_full_ == bin_empty_) {
      if (err) *err = "blind_box needs at least one object of kind \"can\" and the two bins named by task.params "
                      "bin_full ('" + p_.bin_full + "') and bin_empty ('" + p_.bin_empty + "')";
      return false;
    }
    if (cans_.size() != p_.fill.size()) {
      if (err) *err = "task.params.fill has " + std::to_string(p_.fill.size()) + " entries for " +
                      std::to_string(cans_.size()) + " can(s)";
      return false;
    }
    for (auto& c : cans_) c.z0 = sim.objects()[static_cast<size_t>(c.index)].pose.translation().z();
    return true;
  }

  void update(const Sim& sim) override {
    const auto& objs = sim.objects();
    contact_ = false;
    for (auto& c : cans_) {
      const ObjectState& s = objs[static_cast<size_t>(c.index)];
      contact_ = contact_ || s.robot_contact;
      c.held = s.grasped;
      c.lifted = c.lifted || (c.held && s.pose.translation().z() > c.z0 + p_.lift_height);
      c.bin = -1;
      for (size_t i = 0; i < bins_.size(); ++i)
        if (inside(bins_[i], c, s.pose.translation())) c.bin = static_cast<int>(i);
      const bool still = !c.held && !s.robot_contact && s.v.norm() < p_.rest_speed;
      c.still_s = still ? c.still_s + sim.scene().dt_control : 0.0;
      c.touches_outside = false;
      for (size_t k = 0; k < sim.contacts().size(); ++k) {
        const ContactPoint cp = sim.contacts().point(k);
        const int other = cp.object1 == c.index ? cp.object2 : cp.object2 == c.index ? cp.object1 : -2;
        if (other >= 0 && !is_bin(other)) c.touches_outside = true;
      }
      c.fell = s.pose.translation().z() < p_.fall_z;
    }
  }

  void truth(std::vector<ObjectState>* objects) const override {
    for (const auto& c : cans_) {
      ObjectState& s = (*objects)[static_cast<size_t>(c.index)];
      s.mass = c.mass;
      s.can_full = c.full ? 1 : 0;
      s.in_bin = c.bin >= 0 ? bins_[static_cast<size_t>(c.bin)].index : -1;
    }
  }

  void evaluate() override {
    if (outcome_.final) return;
    int sorted = 0;
    for (const auto& c : cans_) {
      const bool rests = c.still_s >= p_.rest_s;
      const int right = c.full ? bin_full_ : bin_empty_;
      if (rests && c.bin == right) {
        ++sorted;
      } else if (rests && c.bin >= 0) {
        return fail(c, "wrong_bin", "rests in " + bins_[static_cast<size_t>(c.bin)].name + ", the bin for " +
                                        (c.full ? "empty" : "full") + " cans");
      } else if (c.lifted && !c.held && c.bin < 0 && (c.touches_outside || rests || c.fell)) {
        return fail(c, "dropped", "dropped outside the bins after the lift");
      }
    }
    outcome_.value = static_cast<double>(sorted) / static_cast<double>(cans_.size());
    if (sorted == static_cast<int>(cans_.size())) {
      outcome_.status = TaskOutcome::Status::kSuccess;
      outcome_.code = "sorted";
      outcome_.final = true;
      std::ostringstream m;
      m << "blind_box: sorted (" << sorted << " can" << (sorted > 1 ? "s" : "") << " in the bin for its mass)";
      outcome_.reason = m.str();
    }
  }

  void finish() override {
    if (outcome_.status == TaskOutcome::Status::kPending) {
      for (const auto& c : cans_) {
        const int right = c.full ? bin_full_ : bin_empty_;
        if (c.bin != right || c.still_s < p_.rest_s) {
          fail(c, "not_sorted", c.lifted ? "not in a bin at the end (still held or moving)" : "never lifted");
          break;
        }
      }
    }
    outcome_.final = true;
  }

 private:
  struct Can {
    int index = -1;
    std::string name;
    bool full = false;
    double mass = 0, radius = 0, height = 0, z0 = 0;
    bool held = false, lifted = false, touches_outside = false, fell = false;
    int bin = -1;         // into bins_
    double still_s = 0;   // how long it has rested [s]
  };
  struct Bin {
    int index;
    std::string name;
    Pose pose;                 // its centre (the outer box's), world
    Eigen::Vector2d half_in;   // the inner footprint's half lengths [m], bin frame
    double top_z;              // the walls' top, world [m]
  };

  bool inside(const Bin& b, const Can& c, const Eigen::Vector3d& p) const {
    const Eigen::Vector3d l = b.pose.inverse() * p;
    return std::fabs(l.x()) <= b.half_in.x() && std::fabs(l.y()) <= b.half_in.y() && p.z() < b.top_z + 0.5 * c.height;
  }
  bool is_bin(int object) const {
    for (const auto& b : bins_)
      if (b.index == object) return true;
    return false;
  }
  void fail(const Can& c, const char* code, const std::string& what) {
    outcome_.status = TaskOutcome::Status::kFailure;
    outcome_.code = code;
    outcome_.final = true;
    outcome_.reason = "blind_box: " + c.name + " (" + (c.full ? "full" : "empty") + ") " + what;
  }

  BlindBoxParams p_;
  std::vector<Can> cans_;
  std::vector<Bin> bins_;
  int bin_full_ = -1, bin_empty_ = -1;
};

}  // namespace

std::unique_ptr<Task> make_blind_box_task() { return std::make_unique<BlindBoxTask>(); }

}  // namespace tao::sim
