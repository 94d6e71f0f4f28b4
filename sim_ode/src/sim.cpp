// sim.cpp — the emulated robot and scene, one control period per step() (sim.hpp).
#include "tao/sim/sim.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

namespace tao::sim {

namespace {
constexpr int kMaxContactsPerPair = 8;     // ODE contact points per geom pair (box-box needs up to 8)
constexpr size_t kMaxContactJoints = 512;  // per physics step; beyond this contacts are dropped and counted
constexpr size_t kRowsPerContact = 3;   // feedback slots per contact: normal and two friction rows
constexpr unsigned long kCatRobot = 1ul;   // collide bits: the robot never collides with itself
constexpr unsigned long kCatEnv = 2ul;
constexpr double kContactFreeBelow = 0.8;  // bounded friction of every contact under 80 % of mu N: free again
constexpr double kRowArm = 1.0;            // [m] contact point to the far anchor of a free contact row
// Shear stiffness (and damping) of a robot patch contact = this fraction of its normal k (and c). A compliant
// surface shears as well as it compresses: for an elastic layer k_t / k_n = G / E = 1 / (2 (1 + nu)), 0.4 at
// nu = 0.25 (foams: nu ~ 0.1-0.3). Rigid stick (friction rows as velocity constraints, CFM ~ 0) in series with
// the servos' velocity constraints made the tangential force a relay: any sub-micrometre mismatch of the joint
// set-points saturated friction at +-mu N (a 1 urad command ripple gave a +-5.6 N square wave), and with the
// firmware's tangential admittance, its F/T filter and the servo that relay oscillated at 18.5 Hz.
constexpr double kShearRatio = 0.4;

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
  if (contacts_) dJointGroupDestroy(contacts_);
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
  contacts_ = dJointGroupCreate(0);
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
    mo.robot_category = kCatRobot;
    mo.robot_collides = ~kCatRobot;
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
    tags_.push_back(GeomTag{-1, robot_material_});
    for (dGeomID g : model_.geoms()) dGeomSetData(g, &tags_.back());
    std::vector<double> q0(static_cast<size_t>(model_.num_joints()), 0.0);
    if (!rb.q0.empty() && rb.q0.size() != q0.size()) {
      if (err) *err = "robot.q0 has " + std::to_string(rb.q0.size()) + " values, the arm " + std::to_string(q0.size()) + " joints";
      return false;
    }
    for (size_t i = 0; i < rb.q0.size(); ++i) q0[i] = rb.q0[i];
    model_.set_configuration(q0);
    servo_.init(&model_, scene.servo);
    ft_.init(scene.ft);
    last_cmd_.mode = ServoMode::kHold;
    last_cmd_.q_cmd = q0;
  }
  if (!build_objects(err)) return false;
  for (dBodyID b : model_.bodies()) bodies_.push_back(b);
  for (const auto& o : objs_)
    if (o.body) bodies_.push_back(o.body);
  env_has_bodies_ = bodies_.size() > model_.bodies().size();
  saved_.resize(bodies_.size());
  feedback_.resize(kRowsPerContact * kMaxContactJoints);
  recs_.reserve(kMaxContactJoints);
  obj_state_.resize(objs_.size());
  for (size_t i = 0; i < objs_.size(); ++i) obj_state_[i].name = objs_[i].spec.name;
  cycle_ = 0;
  emit(Event::kStart, "scene " + scene.name);
  return true;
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
    tags_.push_back(GeomTag{static_cast<int>(objs_.size()), mat});
    GeomTag* tag = &tags_.back();
    auto place = [&](dGeomID g, dBodyID b, const Pose& T) {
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
      dGeomSetCategoryBits(g, kCatEnv);
      dGeomSetCollideBits(g, ~0ul);
      dGeomSetData(g, tag);
    };
    switch (spec.kind) {
      case ObjectKind::kPlane: {
        const Eigen::Vector3d n = pose.linear().col(2);
        o.geom = dCreatePlane(env_space_, n.x(), n.y(), n.z(), n.dot(pose.translation()));
        dGeomSetCategoryBits(o.geom, kCatEnv);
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
        place(o.geom, o.body, pose);
        break;
      }
      case ObjectKind::kPump: {
        const PumpSpec& p = spec.pump;
        o.base_geom = dCreateBox(env_space_, spec.size.x(), spec.size.y(), spec.size.z());
        place(o.base_geom, nullptr, pose);
        o.geom = dCreateBox(env_space_, p.head_size.x(), p.head_size.y(), p.head_size.z());
        o.body = dBodyCreate(world_);
        dMass m;
        dMassSetBoxTotal(&m, p.head_mass, p.head_size.x(), p.head_size.y(), p.head_size.z());
        dBodySetMass(o.body, &m);
        Pose head = pose;
        head.translate(Eigen::Vector3d(0, 0, 0.5 * (spec.size.z() + p.head_size.z())));
        place(o.geom, o.body, head);
        // The head slides on the pump's z axis; slider position 0 = at rest on the top stop, negative = pressed.
        o.slider = dJointCreateSlider(world_, nullptr);
        dJointAttach(o.slider, o.body, nullptr);
        const Eigen::Vector3d ax = pose.linear().col(2);
        dJointSetSliderAxis(o.slider, ax.x(), ax.y(), ax.z());
        dJointSetSliderParam(o.slider, dParamHiStop, 0.0);
        dJointSetSliderParam(o.slider, dParamLoStop, -p.travel_max);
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

void Sim::near_callback(void* data, dGeomID g1, dGeomID g2) { static_cast<Sim*>(data)->collide(g1, g2); }

void Sim::collide(dGeomID g1, dGeomID g2) {
  // The side with a body comes first, so a contact joint's f1 always acts on a real body.
  if (!dGeomGetBody(g1)) std::swap(g1, g2);
  dBodyID b1 = dGeomGetBody(g1), b2 = dGeomGetBody(g2);
  if (!b1 || (b2 && dAreConnectedExcluding(b1, b2, dJointTypeContact))) return;  // jointed bodies: no contact
  const auto* t1 = static_cast<const GeomTag*>(dGeomGetData(g1));
  const auto* t2 = static_cast<const GeomTag*>(dGeomGetData(g2));
  if (t1->object >= 0 && t1->object == t2->object) return;  // parts of one object (pump head in its housing)
  dContactGeom cg[kMaxContactsPerPair];
  const int n = dCollide(g1, g2, kMaxContactsPerPair, cg, sizeof(dContactGeom));
  if (n <= 0) return;
  double k, c, mu;
  materials_.pair(t1->material, t2->material, &k, &c, &mu);
  // A servo-held tool touching the scene: one contact at the patch's depth-weighted centroid with the mean
  // depth and the patch's k and c. Same resultant force and moment as the n points with k/n each (the arm's
  // servos, not the patch, give the rotational stiffness), at a quarter of the LCP rows (contact.hpp).
  int n_rows = n;
  if (scene_.robot_contact_patch && n > 1 && (t1->object < 0 || t2->object < 0)) {
    double wsum = 0, dsum = 0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), nrm = Eigen::Vector3d::Zero(), pm = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      const double w = std::max(cg[i].depth, 0.0);
      p += w * Eigen::Vector3d(cg[i].pos[0], cg[i].pos[1], cg[i].pos[2]);
      pm += Eigen::Vector3d(cg[i].pos[0], cg[i].pos[1], cg[i].pos[2]);
      nrm += Eigen::Vector3d(cg[i].normal[0], cg[i].normal[1], cg[i].normal[2]);
      wsum += w;
      dsum += cg[i].depth;
    }
    p = wsum > 0 ? Eigen::Vector3d(p / wsum) : Eigen::Vector3d(pm / n);
    nrm.normalize();
    for (int a = 0; a < 3; ++a) {
      cg[0].pos[a] = p[a];
      cg[0].normal[a] = nrm[a];
    }
    cg[0].depth = dsum / n;
    n_rows = 1;
  }
  const bool patch = scene_.robot_contact_patch && (t1->object < 0 || t2->object < 0) && mu > 0;
  // Otherwise, per patch: n points share the stiffness and damping (contact.hpp).
  const ContactParams cp = contact_from_spring(k / n_rows, c / n_rows, h_);
  for (int i = 0; i < n_rows; ++i) {
    if (recs_.size() >= kMaxContactJoints) return;
    ContactRec r{};
    r.obj_a = t1->object;
    r.obj_b = t2->object;
    r.depth = cg[i].depth;
    r.ct.geom = cg[i];
    r.ct.surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1;
    r.ct.surface.mu = mu;
    r.ct.surface.soft_erp = cp.erp;
    r.ct.surface.soft_cfm = cp.cfm;
    r.b1 = b1;
    r.b2 = b2;
    if (patch && n_rows == 1) attach_anchor(g1, g2, k, c, &r);
    recs_.push_back(r);
  }
}

namespace {
Eigen::Vector3d body_to_world(dBodyID b, const Eigen::Vector3d& p) {
  if (!b) return p;
  dVector3 w;
  dBodyGetRelPointPos(b, p.x(), p.y(), p.z(), w);
  return Eigen::Vector3d(w[0], w[1], w[2]);
}
Eigen::Vector3d world_to_body(dBodyID b, const Eigen::Vector3d& p) {
  if (!b) return p;
  dVector3 l;
  dBodyGetPosRelPoint(b, p.x(), p.y(), p.z(), l);
  return Eigen::Vector3d(l[0], l[1], l[2]);
}
}  // namespace

void Sim::attach_anchor(dGeomID g1, dGeomID g2, double k, double c, ContactRec* r) {
  // The pair's stick anchor (created where it first touches, or after it separated), and the tool point's
  // displacement from it along ODE's friction directions: the shear spring's extension.
  size_t a = 0;
  while (a < anchors_.size() && !(anchors_[a].g1 == g1 && anchors_[a].g2 == g2)) ++a;
  const Eigen::Vector3d p(r->ct.geom.pos[0], r->ct.geom.pos[1], r->ct.geom.pos[2]);
  if (a == anchors_.size()) anchors_.push_back(Anchor{g1, g2, r->b1, r->b2, world_to_body(r->b1, p), world_to_body(r->b2, p), true});
  Anchor& an = anchors_[a];
  an.seen = true;
  const Eigen::Vector3d disp = body_to_world(an.b1, an.p1) - body_to_world(an.b2, an.p2);
  dVector3 t1, t2;
  dPlaneSpace(r->ct.geom.normal, t1, t2);
  r->anchor = static_cast<int>(a);
  r->disp_t[0] = disp.dot(Eigen::Vector3d(t1[0], t1[1], t1[2]));
  r->disp_t[1] = disp.dot(Eigen::Vector3d(t2[0], t2[1], t2[2]));
  const ContactParams sp = contact_from_spring(kShearRatio * k, kShearRatio * c, h_);
  r->erp_t = sp.erp;
  r->cfm_t = sp.cfm;
  // Bounded rows (the contact joint): the same spring-damper rows, rhs = -ERP/h disp and CFM, within the
  // friction pyramid (dContactMotionN sets a friction row's rhs, dContactSlipN its CFM).
  r->ct.surface.mode |= dContactMotion1 | dContactMotion2 | dContactSlip1 | dContactSlip2;
  r->ct.surface.motion1 = -sp.erp / h_ * r->disp_t[0];
  r->ct.surface.motion2 = -sp.erp / h_ * r->disp_t[1];
  r->ct.surface.slip1 = sp.cfm;
  r->ct.surface.slip2 = sp.cfm;
}

void Sim::update_anchors() {
  // After the step: a friction row at its bound slips, so its anchor slides until the shear spring carries
  // the friction force (k_t disp = -lambda_t); a contact that no longer presses lets go of its anchor.
  for (size_t i = 0; i < recs_.size(); ++i) {
    const ContactRec& r = recs_[i];
    if (r.anchor < 0) continue;
    Anchor& an = anchors_[static_cast<size_t>(r.anchor)];
    const dReal* n = r.ct.geom.normal;
    dVector3 t1, t2;
    dPlaneSpace(n, t1, t2);
    const Eigen::Vector3d t[2] = {Eigen::Vector3d(t1[0], t1[1], t1[2]), Eigen::Vector3d(t2[0], t2[1], t2[2])};
    const Eigen::Vector3d f = contact_force(i);
    const double fn = f.dot(Eigen::Vector3d(n[0], n[1], n[2]));
    const double bound = r.ct.surface.mu * std::max(fn, 0.0);
    const double k_t = r.erp_t / (h_ * r.cfm_t);  // ERP / (h CFM) = k
    const Eigen::Vector3d p1 = body_to_world(an.b1, an.p1);
    Eigen::Vector3d p2 = body_to_world(an.b2, an.p2);
    bool moved = false;
    for (int k = 0; k < 2; ++k) {
      const double ft = f.dot(t[k]);
      if (fn > 0 && std::fabs(ft) < (1.0 - 1e-9) * bound) continue;  // sticking (or creeping in the spring)
      const double target = fn > 0 ? -ft / k_t : 0.0;
      p2 += ((p1 - p2).dot(t[k]) - target) * t[k];
      moved = true;
    }
    if (moved) an.p2 = world_to_body(an.b2, p2);
  }
  size_t w = 0;  // drop the anchors of pairs that did not touch this step
  for (size_t a = 0; a < anchors_.size(); ++a)
    if (anchors_[a].seen) {
      anchors_[w] = anchors_[a];
      anchors_[w++].seen = false;
    }
  anchors_.resize(w);
}

void Sim::create_contact_joints() {
  for (size_t i = 0; i < recs_.size(); ++i) {
    ContactRec& r = recs_[i];
    dJointFeedback* fb = &feedback_[kRowsPerContact * i];
    if (!contacts_free_) {
      r.n_joints = 1;
      r.joint = dJointCreateContact(world_, contacts_, &r.ct);
      dJointAttach(r.joint, r.b1, r.b2);
      dJointSetFeedback(r.joint, fb);
      continue;
    }
    // The contact joint's rows, unbounded: each one a distance constraint (ODE's DBall) between the contact
    // point on body 1 and a point 1 m away along the row's direction d (on body 2 or in the world). Its row
    // is J = [d, (p - c1) x d | -d, -(p - c2) x d] with rhs ERP/h (target - distance) and CFM, exactly the
    // contact joint's: normal with the soft ERP/CFM and target 1 m + depth (so rhs = ERP depth / h), the two
    // friction directions of dPlaneSpace with ERP 0 (rhs 0) and the world CFM.
    const dReal* n = r.ct.geom.normal;
    const dReal* p = r.ct.geom.pos;
    dVector3 t1, t2;
    dPlaneSpace(n, t1, t2);
    const dReal* dirs[3] = {n, t1, t2};
    r.n_joints = r.ct.surface.mu > 0 ? 3 : 1;
    for (int k = 0; k < r.n_joints; ++k) {
      const dReal* d = dirs[k];
      dJointID j = dJointCreateDBall(world_, contacts_);
      dJointAttach(j, r.b1, r.b2);
      // A sheared patch contact (r.anchor >= 0): the far anchor is set back by the displacement, so the row
      // is the shear spring-damper (rhs -ERP_t disp / h, CFM_t), the contact joint's bounded row exactly.
      const double arm = kRowArm + (k > 0 && r.anchor >= 0 ? r.disp_t[k - 1] : 0.0);
      dJointSetDBallAnchor1(j, p[0], p[1], p[2]);
      dJointSetDBallAnchor2(j, p[0] - arm * d[0], p[1] - arm * d[1], p[2] - arm * d[2]);
      dJointSetDBallDistance(j, kRowArm + (k == 0 ? r.ct.geom.depth : 0.0));
      const bool shear = k > 0 && r.anchor >= 0;
      dJointSetDBallParam(j, dParamERP, k == 0 ? r.ct.surface.soft_erp : shear ? r.erp_t : 0.0);
      dJointSetDBallParam(j, dParamCFM, k == 0 ? r.ct.surface.soft_cfm : shear ? r.cfm_t : scene_.joint_cfm);
      dJointSetFeedback(j, fb + k);
      if (k == 0) r.joint = j;
    }
  }
}

Eigen::Vector3d Sim::contact_force(size_t i) const {
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  for (int k = 0; k < recs_[i].n_joints; ++k) {
    const dJointFeedback& fb = feedback_[kRowsPerContact * i + static_cast<size_t>(k)];
    f += Eigen::Vector3d(fb.f1[0], fb.f1[1], fb.f1[2]);
  }
  return f;
}

bool Sim::check_contacts() {
  // The contact joint's bounds: lambda_n >= 0 and the friction pyramid of dContactApprox1,
  // |lambda_t1|, |lambda_t2| <= mu lambda_n along ODE's tangents (dPlaneSpace of the normal). Every row's
  // force acts at the contact point along its direction, so the feedback f1 on body 1 is
  // n lambda_n + t1 lambda_t1 + t2 lambda_t2 and each lambda is one dot product.
  bool all_well_inside = true;
  for (size_t i = 0; i < recs_.size(); ++i) {
    const ContactRec& r = recs_[i];
    const dReal* n = r.ct.geom.normal;
    dVector3 t1, t2;
    dPlaneSpace(n, t1, t2);
    const Eigen::Vector3d f = contact_force(i);
    const double fn = f.dot(Eigen::Vector3d(n[0], n[1], n[2]));
    const double ft1 = std::fabs(f.dot(Eigen::Vector3d(t1[0], t1[1], t1[2])));
    const double ft2 = std::fabs(f.dot(Eigen::Vector3d(t2[0], t2[1], t2[2])));
    const bool friction = r.ct.surface.mu > 0;  // frictionless: no friction rows to check
    const double bound = friction ? r.ct.surface.mu * std::max(fn, 0.0) : dInfinity;
    if (contacts_free_ && (fn < 0 || ft1 > bound || ft2 > bound)) {
      contacts_free_ = false;  // pulling or slipping: this step again with the contact joints, and the next ones
      return true;
    }
    all_well_inside = all_well_inside && fn > 0 && ft1 <= kContactFreeBelow * bound && ft2 <= kContactFreeBelow * bound;
  }
  if (!contacts_free_ && all_well_inside) contacts_free_ = true;  // sticking again: free from the next step
  return false;
}

void Sim::apply_forces() {
  if (has_robot_) servo_.apply();
  const double t = time_s();
  for (auto& o : objs_) {
    if (!o.body) continue;
    Eigen::Vector3d f = o.ext_force;
    for (const auto& p : scene_.perturbations)
      if (p.kind == "push" && p.object == o.spec.name && t >= p.t_start && t < p.t_end) f += p.force;
    if (f.squaredNorm() > 0) dBodyAddForce(o.body, f.x(), f.y(), f.z());
    if (o.slider) {
      // Pump spring along +axis on the head: preloaded against the top stop, plus damping.
      const PumpSpec& p = o.spec.pump;
      const double x = dJointGetSliderPosition(o.slider);
      const double xd = dJointGetSliderPositionRate(o.slider);
      dJointAddSliderForce(o.slider, p.spring_k * (-x + p.preload) - p.spring_c * xd);
    }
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
  recs_.clear();
  dSpaceCollide2(reinterpret_cast<dGeomID>(robot_space_), reinterpret_cast<dGeomID>(env_space_), this,
                 &Sim::near_callback);
  if (env_has_bodies_)
    dSpaceCollide2(reinterpret_cast<dGeomID>(torso_space_), reinterpret_cast<dGeomID>(env_space_), this,
                   &Sim::near_callback);
  dSpaceCollide(env_space_, this, &Sim::near_callback);
  if (scene_.solver_iterations > 0) {
    contacts_free_ = false;
    create_contact_joints();
    if (has_robot_) model_.capture_joint_frames();
    apply_forces();
    dWorldQuickStep(world_, h);
    update_anchors();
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
  create_contact_joints();
  apply_forces();
  dWorldStep(world_, h);
  bool redo_servo = has_robot_ && servo_.check_bounds();
  bool redo_contacts = check_contacts();
  for (int attempt = 0; redo_servo || redo_contacts; ++attempt) {
    if (attempt > 0) {
      // The redo itself broke a bound of a row that was still free: fall back to the plain problem, every
      // motor bounded and the contact joints (rare: only when contacts and drives change in one step).
      if (has_robot_) servo_.bound_all();
      contacts_free_ = false;
      redo_contacts = true;
    }
    restore_bodies();
    if (redo_contacts) {
      dJointGroupEmpty(contacts_);
      create_contact_joints();
    }
    apply_forces();
    dWorldStep(world_, h);
    if (attempt > 0) break;
    redo_servo = has_robot_ && servo_.check_bounds();
    redo_contacts = check_contacts();
  }
  update_anchors();
}

void Sim::tool_contact_wrench(Eigen::Vector3d* f_w, Eigen::Vector3d* m_w) const {
  // The last substep's contacts on the tool's geoms: each one's force acts along its rows through the
  // contact point (see create_contact_joints), f1 on the body of geom 1.
  f_w->setZero();
  m_w->setZero();
  for (size_t i = 0; i < recs_.size(); ++i) {
    const dContactGeom& g = recs_[i].ct.geom;
    const double side = model_.is_tool_geom(g.g1) ? 1.0 : model_.is_tool_geom(g.g2) ? -1.0 : 0.0;
    if (side == 0.0) continue;
    const Eigen::Vector3d f = side * contact_force(i);
    *f_w += f;
    *m_w += Eigen::Vector3d(g.pos[0], g.pos[1], g.pos[2]).cross(f);
  }
}

void Sim::gather_contacts() {
  for (auto& s : obj_state_) {
    s.force.setZero();
    s.penetration = 0;
  }
  for (const auto& r : recs_) {
    const Eigen::Vector3d f1 = contact_force(static_cast<size_t>(&r - recs_.data()));  // on side a
    auto add = [&](int obj, const Eigen::Vector3d& f, int other) {
      if (obj < 0) return;
      ObjectState& s = obj_state_[static_cast<size_t>(obj)];
      s.in_contact = true;
      s.robot_contact = s.robot_contact || other < 0;
      s.force += f;
      s.penetration = std::max(s.penetration, r.depth);
    };
    add(r.obj_a, f1, r.obj_b);
    add(r.obj_b, -f1, r.obj_a);
  }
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
    } else if (have) {
      last_cmd_ = use;
      servo_.command(use.mode, use.q_cmd);
    } else {
      servo_.command(last_cmd_.mode, last_cmd_.q_cmd);  // hold the last good command
    }
  }
  for (auto& s : obj_state_) {
    s.in_contact = false;
    s.robot_contact = false;
  }
  for (int s = 0; s < scene_.substeps; ++s) {
    substep(h_);
    gather_contacts();  // contact flags: any substep; forces: the last substep
    dJointGroupEmpty(contacts_);
  }
  ++cycle_;

  // Joint values are functions of the body states: checking those (no atan2) catches the same divergence.
  bool finite = true;
  for (dBodyID b : bodies_) {
    const dReal* v[4] = {dBodyGetPosition(b), dBodyGetQuaternion(b), dBodyGetLinearVel(b), dBodyGetAngularVel(b)};
    for (int k = 0; k < 4; ++k) finite = finite && std::isfinite(v[k][0] + v[k][1] + v[k][2] + (k == 1 ? v[k][3] : 0.0));
  }
  for (size_t i = 0; i < objs_.size(); ++i) {
    const Obj& o = objs_[i];
    ObjectState& s = obj_state_[i];
    if (o.body) {
      s.pose = pose_from_body(o.body);
      const dReal* v = dBodyGetLinearVel(o.body);
      s.v = Eigen::Vector3d(v[0], v[1], v[2]);
      finite = finite && s.pose.translation().allFinite() && s.v.allFinite();
    } else {
      s.pose = o.spec.pose;
    }
    if (o.slider) {
      const Eigen::Vector3d ax = o.spec.pose.linear().col(2);
      s.pump_travel = -dJointGetSliderPosition(o.slider);
      s.pump_force = -ax.dot(s.force);
    }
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
    if (model_.ft_model() == FtModel::kNewtonEuler) tool_contact_wrench(&f_c, &m_c);  // joint feedback has them
    model_.ft_wrench(f_c, m_c, h_, w);
    for (size_t i = 0; i < 6; ++i) wrench_true_[i] = w[i];
    ft_saturated_ = ft_.sample(wrench_true_, scene_.dt_control, rng_, &wrench_meas_);
  }
  // Scene outcomes.
  for (size_t i = 0; i < objs_.size(); ++i) {
    Obj& o = objs_[i];
    const ObjectState& s = obj_state_[i];
    if (!o.slider) continue;
    // "too hard" is a failure at any time (also after dispensing: the press must stay below the limit);
    // "dispensed" is the success event when the travel is reached; the outcome is final once the head is
    // released again (travel back under half the dispense travel) or at the first failure.
    std::ostringstream msg;
    if (!o.too_hard && s.pump_force > o.spec.pump.force_limit) {
      o.too_hard = true;
      msg << o.spec.name << ": too hard (" << s.pump_force << " N > " << o.spec.pump.force_limit << " N)";
      emit(Event::kFailure, msg.str());
      outcome_ = true;
    } else if (!o.dispensed && !o.too_hard && s.pump_travel >= o.spec.pump.dispense_travel) {
      o.dispensed = true;
      msg << o.spec.name << ": dispensed (travel " << s.pump_travel * 1e3 << " mm)";
      emit(Event::kSuccess, msg.str());
    } else if (o.dispensed && !o.too_hard && !o.released && s.pump_travel < 0.5 * o.spec.pump.dispense_travel) {
      o.released = true;
      outcome_ = true;
    }
  }
  if (outcome_ && scene_.end_on_outcome) {
    emit(Event::kEnd, "outcome reached");
    done_ = true;
  } else if (time_s() >= scene_.duration_s - 0.5 * scene_.dt_control) {
    emit(Event::kEnd, "duration limit");
    done_ = true;
  }
}

}  // namespace tao::sim
