// sim.cpp — the emulated robot and scene, one control period per step() (sim.hpp). Contacts: contact.cpp;
// the task's process model and outcome: tasks/.
#include "tao/sim/sim.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace tao::sim {

namespace {
struct OdeLibrary {  // dInitODE2 once per process, before any world
  OdeLibrary() { dInitODE2(0); }
  ~OdeLibrary() { dCloseODE(); }
};
void ensure_ode() { static OdeLibrary lib; }
}  // namespace

const char* fault_name(uint32_t bit) {
  switch (bit) {
    case kFaultCmdTimeout: return "CMD_TIMEOUT";
    case kFaultEstop: return "ESTOP";
    case kFaultLockstepTimeout: return "LOCKSTEP_TIMEOUT";
    case kFaultPhysics: return "PHYSICS_DIVERGED";
    default: return "UNKNOWN";
  }
}

std::string fault_names(uint32_t bits) {
  std::string s;
  for (uint32_t b = 1; b != 0; b <<= 1)
    if (bits & b) s += (s.empty() ? "" : "|") + std::string(fault_name(b));
  return s.empty() ? "NONE" : s;
}

Sim::Sim() { ensure_ode(); }

Sim::~Sim() {
  if (contact_group_) dJointGroupDestroy(contact_group_);
  if (space_) dSpaceDestroy(space_);
  if (world_) dWorldDestroy(world_);
}

bool Sim::init(const SceneSpec& scene, uint64_t seed, std::string* err) {
  scene_ = scene;
  rng_.reseed(seed);
  h_ = scene.dt_control / scene.substeps;
  world_ = dWorldCreate();
  // Broadphase: simple spaces (a few dozen geoms; their pair order is deterministic), split so that only pairs
  // that can touch are ever tested: arm x scene, torso x free objects, scene x scene. The arm never collides
  // with itself or the torso (adjacent links overlap by design), so its 11 x 26 pairs are not even looked at.
  space_ = dSimpleSpaceCreate(nullptr);
  robot_space_ = dSimpleSpaceCreate(space_);
  torso_space_ = dSimpleSpaceCreate(space_);
  env_space_ = dSimpleSpaceCreate(space_);
  contact_group_ = dJointGroupCreate(0);
  dWorldSetGravity(world_, scene.gravity.x(), scene.gravity.y(), scene.gravity.z());
  dWorldSetERP(world_, scene.joint_erp);
  dWorldSetCFM(world_, scene.joint_cfm);
  dWorldSetContactSurfaceLayer(world_, 0.0);  // no allowed penetration: a loaded surface sinks exactly F/k
  dWorldSetAutoDisableFlag(world_, 0);        // sleeping bodies would change the physics
  if (scene.solver_iterations > 0) dWorldSetQuickStepNumIterations(world_, scene.solver_iterations);

  Material deflt;
  deflt.name = "default";
  materials_.add(deflt);
  Material steel{"steel", 1e7, 1e4, 0.4};
  materials_.add(steel);
  for (const auto& m : scene.materials) materials_.add(m);
  for (const auto& p : scene.pairs) {
    if (materials_.find(p.a) < 0 || materials_.find(p.b) < 0) {
      if (err) *err = "material_pair " + p.a + "/" + p.b + ": unknown material";
      return false;
    }
    materials_.add_pair(p);
  }

  has_robot_ = scene.has_robot;
  if (has_robot_) {
    const RobotSpec& rb = scene.robot;
    Tree tree;
    if (!tree.load(rb.urdf, err)) return false;
    if (!rb.tool.empty()) {
      Tree tool;
      if (!tool.load(rb.tool, err)) return false;
      if (!tree.graft(tool, rb.arm + "_", err)) return false;
    }
    ModelOptions mo;
    mo.actuated = rb.actuated;
    if (!rb.tool.empty()) {
      // A gripper's fingers: the tool's prismatic joints (gripper.hpp), unless the scene locks them.
      const Tree& t = tree;
      for (const auto& j : t.joints)
        if (j.type == JointType::kPrismatic && j.name.rfind(rb.arm + "_", 0) == 0 && !rb.locked.count(j.name) &&
            t.links[static_cast<size_t>(j.child)].name.find("finger") != std::string::npos)
          mo.fingers.push_back(j.name);
    }
    if (mo.actuated.empty()) {
      // The movable joints on the path root -> flange, root first: the bus order joint1..7.
      int l = tree.link_index(rb.flange_link);
      if (l < 0) {
        if (err) *err = "flange link '" + rb.flange_link + "' not in the URDF";
        return false;
      }
      while (tree.links[static_cast<size_t>(l)].parent_joint >= 0) {
        const auto& j = tree.joints[static_cast<size_t>(tree.links[static_cast<size_t>(l)].parent_joint)];
        if (j.type != JointType::kFixed && !rb.locked.count(j.name)) mo.actuated.insert(mo.actuated.begin(), j.name);
        l = j.parent;
      }
    }
    mo.locked = rb.locked;
    mo.ft_joint = rb.ft_joint;
    mo.ft_frame_link = rb.ft_frame_link;
    mo.ft_model = rb.ft_model;
    if (tree.joint_index(mo.ft_joint) < 0) mo.ft_joint.clear();  // a URDF without a sensor: no F/T
    mo.T_world_base = rb.T_world_base;
    mo.robot_category = kCategoryRobot;
    mo.robot_collides = ~kCategoryRobot;
    if (!model_.build(world_, robot_space_, tree, mo, err)) return false;
    for (dGeomID g : model_.geoms())
      if (!dGeomGetBody(g)) {
        dSpaceRemove(robot_space_, g);
        dSpaceAdd(torso_space_, g);
      }
    robot_material_ = materials_.find(rb.material);
    if (robot_material_ < 0) {
      if (err) *err = "robot material '" + rb.material + "' unknown";
      return false;
    }
    int tool_material = robot_material_;
    if (!rb.tool_material.empty() && (tool_material = materials_.find(rb.tool_material)) < 0) {
      if (err) *err = "robot tool_material '" + rb.tool_material + "' unknown";
      return false;
    }
    tags_.push_back(GeomTag{-1, robot_material_});
    GeomTag* robot_tag = &tags_.back();
    tags_.push_back(GeomTag{-1, tool_material});
    GeomTag* tool_tag = &tags_.back();
    for (dGeomID g : model_.geoms()) dGeomSetData(g, model_.is_tool_geom(g) ? tool_tag : robot_tag);
    std::vector<double> q0(static_cast<size_t>(model_.num_joints()), 0.0);
    if (!rb.q0.empty() && rb.q0.size() != q0.size()) {
      if (err) *err = "robot.q0 has " + std::to_string(rb.q0.size()) + " values, the arm " + std::to_string(q0.size()) + " joints";
      return false;
    }
    for (size_t i = 0; i < rb.q0.size(); ++i) q0[i] = rb.q0[i];
    const std::vector<double> fingers0(static_cast<size_t>(model_.num_fingers()), 0.5 * scene.gripper.opening0);
    model_.set_configuration(q0, fingers0);
    servo_.init(&model_, scene.servo);
    gripper_.init(&model_, world_, scene.gripper);
    ft_.init(scene.ft);
    last_cmd_.mode = ServoMode::kHold;
    last_cmd_.q_cmd = q0;
  }
  if (!scene.task.name.empty() && !(task_ = make_task(scene.task.name))) {
    if (err) *err = "unknown task '" + scene.task.name + "'";
    return false;
  }
  if (task_ && !task_->configure(scene.task, err)) return false;
  if (!build_objects(err)) return false;
  for (dGeomID g : model_.geoms())
    if (has_robot_ && model_.is_tool_geom(g) && !tool_body_) tool_body_ = dGeomGetBody(g);
  for (dBodyID b : model_.bodies()) bodies_.push_back(b);
  for (const auto& o : objs_) {
    if (o.body) bodies_.push_back(o.body);
    object_bodies_.push_back(o.body);
  }
  env_has_bodies_ = bodies_.size() > model_.bodies().size();
  saved_.resize(bodies_.size());
  contacts_.init(world_, contact_group_, &materials_, scene.robot_contact_patch, scene.joint_cfm, h_);
  obj_state_.resize(objs_.size());
  for (size_t i = 0; i < objs_.size(); ++i) {
    obj_state_[i].name = objs_[i].spec.name;
    obj_state_[i].size = objs_[i].spec.size;
    obj_state_[i].mass = objs_[i].body ? objs_[i].spec.mass : 0.0;
  }
  read_object_states();
  if (task_ && !task_->begin(*this, err)) return false;
  if (task_) task_->truth(&obj_state_);  // the task's fields from the start (cycle 0's truth)
  cycle_ = 0;
  emit(Event::kStart, "scene " + scene.name);
  return true;
}

void ObjectBuilder::place(dGeomID g, dBodyID b, const Pose& T) const {
  dReal pos[3];
  dMatrix3 R;
  pose_to_ode(T, pos, R);
  if (b) {
    dBodySetPosition(b, pos[0], pos[1], pos[2]);
    dBodySetRotation(b, R);
    dGeomSetBody(g, b);
  } else {
    dGeomSetPosition(g, pos[0], pos[1], pos[2]);
    dGeomSetRotation(g, R);
  }
  dGeomSetCategoryBits(g, kCategoryEnv);
  dGeomSetCollideBits(g, ~0ul);
  dGeomSetData(g, tag_);
}

bool Sim::build_objects(std::string* err) {
  objs_.clear();
  objs_.reserve(scene_.objects.size());
  for (const auto& spec : scene_.objects) {
    Obj o;
    o.spec = spec;
    const int mat = materials_.find(spec.material);
    if (mat < 0) {
      if (err) *err = "object '" + spec.name + "': unknown material '" + spec.material + "'";
      return false;
    }
    Pose pose = spec.pose;
    for (const auto& p : scene_.perturbations)
      if (p.kind == "pose_noise" && p.object == spec.name)
        for (int k = 0; k < 3; ++k) pose.translation()[k] += p.xyz_sigma[k] * rng_.gaussian();
    o.pose = pose;
    const int index = static_cast<int>(objs_.size());
    tags_.push_back(GeomTag{index, mat});
    GeomTag* tag = &tags_.back();
    ObjectBuilder builder(world_, env_space_, tag);
    switch (spec.kind) {
      case ObjectKind::kPlane: {
        const Eigen::Vector3d n = pose.linear().col(2);
        o.geom = dCreatePlane(env_space_, n.x(), n.y(), n.z(), n.dot(pose.translation()));
        dGeomSetCategoryBits(o.geom, kCategoryEnv);
        dGeomSetCollideBits(o.geom, ~0ul);
        dGeomSetData(o.geom, tag);
        break;
      }
      case ObjectKind::kBox:
      case ObjectKind::kSphere:
      case ObjectKind::kCylinder: {
        dMass m;
        dMassSetZero(&m);
        const bool free = !spec.fixed;  // uniform-density inertia for free bodies only
        if (spec.kind == ObjectKind::kBox) {
          o.geom = dCreateBox(env_space_, spec.size.x(), spec.size.y(), spec.size.z());
          if (free) dMassSetBoxTotal(&m, spec.mass, spec.size.x(), spec.size.y(), spec.size.z());
        } else if (spec.kind == ObjectKind::kSphere) {
          o.geom = dCreateSphere(env_space_, spec.size.x());
          if (free) dMassSetSphereTotal(&m, spec.mass, spec.size.x());
        } else {
          o.geom = dCreateCylinder(env_space_, spec.size.x(), spec.size.y());
          if (free) dMassSetCylinderTotal(&m, spec.mass, 3, spec.size.x(), spec.size.y());
        }
        if (free) {
          o.body = dBodyCreate(world_);
          dBodySetMass(o.body, &m);
        }
        builder.place(o.geom, o.body, pose);
        break;
      }
      default: {  // a task's object (its process model builds it)
        if (!task_) {
          if (err) *err = "object '" + spec.name + "': this kind is a task's object, and the scene names no [task]";
          return false;
        }
        if (!task_->build_object(index, spec, pose, &builder, err)) return false;
        o.body = builder.body;
        o.geom = builder.geom;
        break;
      }
    }
    objs_.push_back(o);
  }
  return true;
}

int Sim::object_index(const std::string& name) const {
  for (size_t i = 0; i < objs_.size(); ++i)
    if (objs_[i].spec.name == name) return static_cast<int>(i);
  return -1;
}

dBodyID Sim::object_body(int i) const { return objs_[static_cast<size_t>(i)].body; }

void Sim::set_external_force(int object, const Eigen::Vector3d& f) { objs_[static_cast<size_t>(object)].ext_force = f; }

void Sim::apply_forces() {
  if (has_robot_) {
    servo_.apply();
    gripper_.apply();
  }
  const double t = time_s();
  for (auto& o : objs_) {
    if (!o.body) continue;
    Eigen::Vector3d f = o.ext_force;
    for (const auto& p : scene_.perturbations)
      if (p.kind == "push" && p.object == o.spec.name && t >= p.t_start && t < p.t_end) f += p.force;
    if (f.squaredNorm() > 0) dBodyAddForce(o.body, f.x(), f.y(), f.z());
  }
  if (task_) task_->apply_forces(*this);
  // A task's force element on the tool (tool_force): on the tool's body, and remembered for the F/T reading.
  task_tool_f_.setZero();
  task_tool_m_.setZero();
  Eigen::Vector3d f, p;
  if (task_ && tool_body_ && task_->tool_force(*this, &f, &p) && f.allFinite() && p.allFinite()) {
    dBodyAddForceAtPos(tool_body_, f.x(), f.y(), f.z(), p.x(), p.y(), p.z());
    task_tool_f_ = f;
    task_tool_m_ = p.cross(f);
  }
}

void Sim::save_bodies() {
  for (size_t i = 0; i < bodies_.size(); ++i) {
    BodyState& s = saved_[i];
    const dBodyID b = bodies_[i];
    std::memcpy(s.p, dBodyGetPosition(b), sizeof s.p);
    std::memcpy(s.q, dBodyGetQuaternion(b), sizeof s.q);
    std::memcpy(s.v, dBodyGetLinearVel(b), sizeof s.v);
    std::memcpy(s.w, dBodyGetAngularVel(b), sizeof s.w);
  }
}

void Sim::restore_bodies() {
  for (size_t i = 0; i < bodies_.size(); ++i) {
    const BodyState& s = saved_[i];
    const dBodyID b = bodies_[i];
    dBodySetPosition(b, s.p[0], s.p[1], s.p[2]);
    dBodySetQuaternion(b, s.q);
    dBodySetLinearVel(b, s.v[0], s.v[1], s.v[2]);
    dBodySetAngularVel(b, s.w[0], s.w[1], s.w[2]);
  }
}

void Sim::substep(double h) {
  contacts_.begin_step();
  contacts_.collide(robot_space_, env_space_);
  if (env_has_bodies_) contacts_.collide(torso_space_, env_space_);
  contacts_.collide(env_space_);
  if (scene_.solver_iterations > 0) {
    contacts_.bound_all();
    contacts_.create_joints();
    if (has_robot_) model_.capture_joint_frames();
    apply_forces();
    dWorldQuickStep(world_, h);
    contacts_.update_anchors();
    return;
  }
  // Optimistic bounds: a motor row whose torque bound is not expected to bind, and the rows of contacts that
  // press and stick, are unbounded, so the direct solver factorizes them with the joint rows instead of
  // pivoting on them (most of dWorldStep's cost; with no bounded row left there is no pivoting at all). If an
  // unbounded row then needed more than its bound (a drive saturating, a contact pulling or slipping), the
  // step is undone and redone with that bound. The LCP matrix is positive definite (CFM > 0), so its solution
  // is unique: an unbounded solution that respects every bound *is* the bounded problem's solution.
  save_bodies();
  if (has_robot_) model_.capture_joint_frames();
  contacts_.create_joints();
  apply_forces();
  dWorldStep(world_, h);
  bool redo_servo = has_robot_ && servo_.check_bounds();
  bool redo_contacts = contacts_.check();
  for (int attempt = 0; redo_servo || redo_contacts; ++attempt) {
    if (attempt > 0) {
      // The redo itself broke a bound of a row that was still free: fall back to the plain problem, every
      // motor bounded and the contact joints (rare: only when contacts and drives change in one step).
      if (has_robot_) servo_.bound_all();
      contacts_.bound_all();
      redo_contacts = true;
    }
    restore_bodies();
    if (redo_contacts) {
      contacts_.clear_joints();
      contacts_.create_joints();
    }
    apply_forces();
    dWorldStep(world_, h);
    if (attempt > 0) break;
    redo_servo = has_robot_ && servo_.check_bounds();
    redo_contacts = contacts_.check();
  }
  contacts_.update_anchors();
}

void Sim::command_gripper(GripperMode mode, double opening_m) {
  gripper_cmd_new_ = true;
  gripper_cmd_mode_ = mode;
  gripper_cmd_opening_ = opening_m;
}

void Sim::emit(Event::Kind k, const std::string& reason) { events_.push_back(Event{cycle_, k, reason}); }

std::vector<Event> Sim::take_events() {
  std::vector<Event> e;
  e.swap(events_);
  return e;
}

void Sim::update_faults(uint32_t now) {
  const uint32_t raised = now & ~faults_;
  if (raised) emit(Event::kFault, "robot fault " + fault_names(raised));
  faults_ = now;
}

void Sim::raise_fault(uint32_t bit) { update_faults(faults_ | bit); }

int Sim::joint_status(int i) const {
  if (faults_) return 3;
  if (servo_.mode() == ServoMode::kDisabled) return 2;
  if (servo_.at_limit(i)) return 1;
  return 0;
}

void Sim::step(const Command* cmd, bool estop_active) {
  if (done_) return;
  const int n = num_joints();
  uint32_t f = faults_;
  if (estop_active) f |= kFaultEstop;
  // A usable command: one value per joint, all finite, a known mode. Out-of-limit values are clamped.
  Command& use = cmd_use_;  // a member: copying into its vector allocates nothing after the first period
  bool have = false;
  if (cmd) {
    bool ok = static_cast<int>(cmd->q_cmd.size()) == n && static_cast<int>(cmd->mode) >= 0 &&
              static_cast<int>(cmd->mode) <= 3;
    for (double v : cmd->q_cmd) ok = ok && std::isfinite(v);
    if (ok) {
      use = *cmd;
      have = true;
      bool clamped = false;
      for (int i = 0; i < n; ++i) {
        const Tree::Joint& jd = model_.joint_def(i);
        if (jd.upper > jd.lower) {
          const double v = std::clamp(use.q_cmd[static_cast<size_t>(i)], jd.lower, jd.upper);
          clamped = clamped || v != use.q_cmd[static_cast<size_t>(i)];
          use.q_cmd[static_cast<size_t>(i)] = v;
        }
      }
      clamped_total_ += clamped ? 1 : 0;
    } else {
      ++rejected_total_;
    }
  }
  if (have) {
    missed_ = 0;
  } else {
    ++missed_;
    ++missed_total_;
    if (missed_ >= scene_.cmd_timeout_cycles) f |= kFaultCmdTimeout;
  }
  // Fault reset handshake: cause gone and a DISABLED/HOLD command.
  if (f && have && (use.mode == ServoMode::kDisabled || use.mode == ServoMode::kHold)) {
    if (!estop_active) f &= ~kFaultEstop;
    f &= ~(kFaultCmdTimeout | kFaultLockstepTimeout);
  }
  update_faults(f);
  if (has_robot_) {
    if (faults_) {
      servo_.fault_stop((faults_ & kFaultEstop) != 0);
      gripper_.fault_stop();
    } else {
      if (have) {
        last_cmd_ = use;
        servo_.command(use.mode, use.q_cmd);
      } else {
        servo_.command(last_cmd_.mode, last_cmd_.q_cmd);  // hold the last good command
      }
      if (gripper_cmd_new_) gripper_.command(gripper_cmd_mode_, gripper_cmd_opening_);
    }
    gripper_cmd_new_ = false;
  }
  for (auto& s : obj_state_) {
    s.in_contact = false;
    s.robot_contact = false;
  }
  for (int s = 0; s < scene_.substeps; ++s) {
    substep(h_);
    contacts_.add_to(&obj_state_);  // contact flags: any substep; forces: the last substep
    contacts_.clear_joints();
  }
  ++cycle_;

  // Joint values are functions of the body states: checking those (no atan2) catches the same divergence.
  bool finite = true;
  for (dBodyID b : bodies_) {
    const dReal* v[4] = {dBodyGetPosition(b), dBodyGetQuaternion(b), dBodyGetLinearVel(b), dBodyGetAngularVel(b)};
    for (int k = 0; k < 4; ++k) finite = finite && std::isfinite(v[k][0] + v[k][1] + v[k][2] + (k == 1 ? v[k][3] : 0.0));
  }
  finite = read_object_states() && finite;
  if (task_) {  // the process state follows the physics, diverged or not (its truth shows what happened)
    task_->update(*this);
    task_->truth(&obj_state_);
  }
  if (!finite) {
    update_faults(faults_ | kFaultPhysics);
    emit(Event::kFailure, "physics diverged (non-finite state)");
    done_ = true;
    return;
  }
  if (has_robot_ && model_.has_ft()) {
    double w[6];
    Eigen::Vector3d f_c = Eigen::Vector3d::Zero(), m_c = Eigen::Vector3d::Zero();
    if (model_.ft_model() == FtModel::kNewtonEuler) {  // the fixed joint's feedback has both
      contacts_.tool_wrench(model_, &f_c, &m_c);
      f_c += task_tool_f_;  // a task's force element on the tool loads the sensor as a contact would
      m_c += task_tool_m_;
      Eigen::Vector3d f_g, m_g;  // a held object's weight and inertia, through the grasp constraint
      gripper_.grasp_wrench(&f_g, &m_g);
      f_c += f_g;
      m_c += m_g;
    }
    model_.ft_wrench(f_c, m_c, h_, w);
    for (size_t i = 0; i < 6; ++i) wrench_true_[i] = w[i];
    ft_saturated_ = ft_.sample(wrench_true_, scene_.dt_control, rng_, &wrench_meas_);
  }
  if (has_robot_) {  // after the F/T reading: a release now must not hide the weld's force of this period
    gripper_.update_grasp(contacts_, object_bodies_);
    for (size_t i = 0; i < obj_state_.size(); ++i) obj_state_[i].grasped = gripper_.grasped() == static_cast<int>(i);
  }
  if (task_) {
    const TaskOutcome::Status before = task_->outcome().status;
    task_->evaluate();
    report_task(before);
  }
  if (outcome_ && scene_.end_on_outcome) {
    emit(Event::kEnd, "outcome reached");
    done_ = true;
  } else if (time_s() >= scene_.duration_s - 0.5 * scene_.dt_control) {
    if (task_) {
      const TaskOutcome::Status before = task_->outcome().status;
      task_->finish();
      report_task(before);
    }
    emit(Event::kEnd, "duration limit");
    done_ = true;
  }
}

bool Sim::read_object_states() {
  bool finite = true;
  for (size_t i = 0; i < objs_.size(); ++i) {
    const Obj& o = objs_[i];
    ObjectState& s = obj_state_[i];
    if (o.body) {
      s.pose = pose_from_body(o.body);
      const dReal* v = dBodyGetLinearVel(o.body);
      s.v = Eigen::Vector3d(v[0], v[1], v[2]);
      finite = finite && s.pose.translation().allFinite() && s.v.allFinite();
    } else {
      s.pose = o.pose;
    }
  }
  return finite;
}

void Sim::report_task(TaskOutcome::Status before) {
  const TaskOutcome& out = task_->outcome();
  if (out.status != before)
    emit(out.status == TaskOutcome::Status::kSuccess ? Event::kSuccess : Event::kFailure, out.reason);
  outcome_ = outcome_ || out.final;
}

}  // namespace tao::sim
