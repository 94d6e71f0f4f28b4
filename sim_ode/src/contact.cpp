// contact.cpp — contact handling (contact.hpp): spring-damper parameters -> ODE ERP/CFM, material pairs, and
// the contacts of each physics step (detection, the robot patch and its shear anchor, free rows, bound check).
#include "tao/sim/contact.hpp"

#include <algorithm>
#include <cmath>

#include "tao/sim/model.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {

namespace {
constexpr int kMaxContactsPerPair = 8;     // ODE contact points per geom pair (box-box needs up to 8)
constexpr size_t kMaxContactJoints = 512;  // per physics step; beyond this contacts are dropped and counted
constexpr size_t kRowsPerContact = 3;      // feedback slots per contact: normal and two friction rows
constexpr double kContactFreeBelow = 0.8;  // bounded friction of every contact under 80 % of mu N: free again
constexpr double kRowArm = 1.0;            // [m] contact point to the far anchor of a free contact row
// Shear stiffness (and damping) of a robot patch contact = this fraction of its normal k (and c). A compliant
// surface shears as well as it compresses: for an elastic layer k_t / k_n = G / E = 1 / (2 (1 + nu)), 0.4 at
// nu = 0.25 (foams: nu ~ 0.1-0.3). Rigid stick (friction rows as velocity constraints, CFM ~ 0) in series with
// the servos' velocity constraints made the tangential force a relay: any sub-micrometre mismatch of the joint
// set-points saturated friction at +-mu N (a 1 urad command ripple gave a +-5.6 N square wave), and with the
// firmware's tangential admittance, its F/T filter and the servo that relay oscillated at 18.5 Hz.
constexpr double kShearRatio = 0.4;

Eigen::Vector3d vec3(const dReal* v) { return Eigen::Vector3d(v[0], v[1], v[2]); }
// ODE's friction directions for normal n (dPlaneSpace): the pyramid's axes of dContactApprox1.
void tangents(const dReal* n, Eigen::Vector3d t[2]) {
  dVector3 t1, t2;
  dPlaneSpace(n, t1, t2);
  t[0] = vec3(t1);
  t[1] = vec3(t2);
}
Eigen::Vector3d body_to_world(dBodyID b, const Eigen::Vector3d& p) {
  if (!b) return p;
  dVector3 w;
  dBodyGetRelPointPos(b, p.x(), p.y(), p.z(), w);
  return vec3(w);
}
Eigen::Vector3d world_to_body(dBodyID b, const Eigen::Vector3d& p) {
  if (!b) return p;
  dVector3 l;
  dBodyGetPosRelPoint(b, p.x(), p.y(), p.z(), l);
  return vec3(l);
}
}  // namespace

ContactParams contact_from_spring(double k, double c, double h) {
  ContactParams p;
  const double denom = h * k + c;
  p.erp = h * k / denom;
  p.cfm = 1.0 / denom;
  return p;
}

int MaterialTable::find(const std::string& name) const {
  for (size_t i = 0; i < materials_.size(); ++i)
    if (materials_[i].name == name) return static_cast<int>(i);
  return -1;
}

int MaterialTable::add(const Material& m) {
  const int i = find(m.name);
  if (i >= 0) {
    materials_[static_cast<size_t>(i)] = m;
    return i;
  }
  materials_.push_back(m);
  return static_cast<int>(materials_.size()) - 1;
}

void MaterialTable::pair(int a, int b, double* k, double* c, double* mu) const {
  const Material& ma = at(a);
  const Material& mb = at(b);
  *k = 1.0 / (1.0 / ma.stiffness + 1.0 / mb.stiffness);
  *c = 1.0 / (1.0 / ma.damping + 1.0 / mb.damping);
  *mu = std::sqrt(ma.mu * mb.mu);
  for (const auto& p : pairs_)
    if ((p.a == ma.name && p.b == mb.name) || (p.a == mb.name && p.b == ma.name)) *mu = p.mu;
}

void Contacts::init(dWorldID world, dJointGroupID group, const MaterialTable* materials, bool robot_patch,
                    double joint_cfm, double h_s) {
  world_ = world;
  group_ = group;
  materials_ = materials;
  robot_patch_ = robot_patch;
  joint_cfm_ = joint_cfm;
  h_ = h_s;
  free_ = true;
  feedback_.resize(kRowsPerContact * kMaxContactJoints);
  recs_.reserve(kMaxContactJoints);
}

void Contacts::near_callback(void* data, dGeomID g1, dGeomID g2) { static_cast<Contacts*>(data)->collide_pair(g1, g2); }

void Contacts::collide(dSpaceID a, dSpaceID b) {
  dSpaceCollide2(reinterpret_cast<dGeomID>(a), reinterpret_cast<dGeomID>(b), this, &Contacts::near_callback);
}

void Contacts::collide(dSpaceID s) { dSpaceCollide(s, this, &Contacts::near_callback); }

void Contacts::collide_pair(dGeomID g1, dGeomID g2) {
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
  materials_->pair(t1->material, t2->material, &k, &c, &mu);
  // A servo-held tool touching the scene: one contact at the patch's depth-weighted centroid with the mean
  // depth and the patch's k and c. Same resultant force and moment as the n points with k/n each (the arm's
  // servos, not the patch, give the rotational stiffness), at a quarter of the LCP rows (contact.hpp).
  int n_rows = n;
  if (robot_patch_ && n > 1 && (t1->object < 0 || t2->object < 0)) {
    double wsum = 0, dsum = 0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), nrm = Eigen::Vector3d::Zero(), pm = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      const double w = std::max(cg[i].depth, 0.0);
      p += w * vec3(cg[i].pos);
      pm += vec3(cg[i].pos);
      nrm += vec3(cg[i].normal);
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
  const bool patch = robot_patch_ && (t1->object < 0 || t2->object < 0) && mu > 0;
  // Otherwise, per patch: n points share the stiffness and damping (contact.hpp).
  const ContactParams cp = contact_from_spring(k / n_rows, c / n_rows, h_);
  for (int i = 0; i < n_rows; ++i) {
    if (recs_.size() >= kMaxContactJoints) {
      dropped_ += static_cast<uint64_t>(n_rows - i);
      return;
    }
    Rec r{};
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

void Contacts::attach_anchor(dGeomID g1, dGeomID g2, double k, double c, Rec* r) {
  // The pair's stick anchor (created where it first touches, or after it separated), and the tool point's
  // displacement from it along ODE's friction directions: the shear spring's extension.
  size_t a = 0;
  while (a < anchors_.size() && !(anchors_[a].g1 == g1 && anchors_[a].g2 == g2)) ++a;
  const Eigen::Vector3d p = vec3(r->ct.geom.pos);
  if (a == anchors_.size()) anchors_.push_back(Anchor{g1, g2, r->b1, r->b2, world_to_body(r->b1, p), world_to_body(r->b2, p), true});
  Anchor& an = anchors_[a];
  an.seen = true;
  const Eigen::Vector3d disp = body_to_world(an.b1, an.p1) - body_to_world(an.b2, an.p2);
  Eigen::Vector3d t[2];
  tangents(r->ct.geom.normal, t);
  r->anchor = static_cast<int>(a);
  r->disp_t[0] = disp.dot(t[0]);
  r->disp_t[1] = disp.dot(t[1]);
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

void Contacts::update_anchors() {
  // After the step: a friction row at its bound slips, so its anchor slides until the shear spring carries
  // the friction force (k_t disp = -lambda_t); a contact that no longer presses lets go of its anchor.
  for (size_t i = 0; i < recs_.size(); ++i) {
    const Rec& r = recs_[i];
    if (r.anchor < 0) continue;
    Anchor& an = anchors_[static_cast<size_t>(r.anchor)];
    Eigen::Vector3d t[2];
    tangents(r.ct.geom.normal, t);
    const Eigen::Vector3d f = force(i);
    const double fn = f.dot(vec3(r.ct.geom.normal));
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

void Contacts::create_joints() {
  for (size_t i = 0; i < recs_.size(); ++i) {
    Rec& r = recs_[i];
    dJointFeedback* fb = &feedback_[kRowsPerContact * i];
    if (!free_) {
      r.n_joints = 1;
      r.joint = dJointCreateContact(world_, group_, &r.ct);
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
      dJointID j = dJointCreateDBall(world_, group_);
      dJointAttach(j, r.b1, r.b2);
      // A sheared patch contact (r.anchor >= 0): the far anchor is set back by the displacement, so the row
      // is the shear spring-damper (rhs -ERP_t disp / h, CFM_t), the contact joint's bounded row exactly.
      const double arm = kRowArm + (k > 0 && r.anchor >= 0 ? r.disp_t[k - 1] : 0.0);
      dJointSetDBallAnchor1(j, p[0], p[1], p[2]);
      dJointSetDBallAnchor2(j, p[0] - arm * d[0], p[1] - arm * d[1], p[2] - arm * d[2]);
      dJointSetDBallDistance(j, kRowArm + (k == 0 ? r.ct.geom.depth : 0.0));
      const bool shear = k > 0 && r.anchor >= 0;
      dJointSetDBallParam(j, dParamERP, k == 0 ? r.ct.surface.soft_erp : shear ? r.erp_t : 0.0);
      dJointSetDBallParam(j, dParamCFM, k == 0 ? r.ct.surface.soft_cfm : shear ? r.cfm_t : joint_cfm_);
      dJointSetFeedback(j, fb + k);
      if (k == 0) r.joint = j;
    }
  }
}

Eigen::Vector3d Contacts::force(size_t i) const {
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  for (int k = 0; k < recs_[i].n_joints; ++k) {
    const dJointFeedback& fb = feedback_[kRowsPerContact * i + static_cast<size_t>(k)];
    f += vec3(fb.f1);
  }
  return f;
}

ContactPoint Contacts::point(size_t i) const {
  const Rec& r = recs_[i];
  ContactPoint c;
  c.g1 = r.ct.geom.g1;
  c.g2 = r.ct.geom.g2;
  c.object1 = r.obj_a;
  c.object2 = r.obj_b;
  c.pos = vec3(r.ct.geom.pos);
  c.normal = vec3(r.ct.geom.normal);
  c.depth = r.depth;
  c.force = force(i);
  return c;
}

bool Contacts::check() {
  // The contact joint's bounds: lambda_n >= 0 and the friction pyramid of dContactApprox1,
  // |lambda_t1|, |lambda_t2| <= mu lambda_n along ODE's tangents (dPlaneSpace of the normal). Every row's
  // force acts at the contact point along its direction, so the feedback f1 on body 1 is
  // n lambda_n + t1 lambda_t1 + t2 lambda_t2 and each lambda is one dot product.
  bool all_well_inside = true;
  for (size_t i = 0; i < recs_.size(); ++i) {
    const Rec& r = recs_[i];
    Eigen::Vector3d t[2];
    tangents(r.ct.geom.normal, t);
    const Eigen::Vector3d f = force(i);
    const double fn = f.dot(vec3(r.ct.geom.normal));
    const double ft1 = std::fabs(f.dot(t[0]));
    const double ft2 = std::fabs(f.dot(t[1]));
    const bool friction = r.ct.surface.mu > 0;  // frictionless: no friction rows to check
    const double bound = friction ? r.ct.surface.mu * std::max(fn, 0.0) : dInfinity;
    if (free_ && (fn < 0 || ft1 > bound || ft2 > bound)) {
      free_ = false;  // pulling or slipping: this step again with the contact joints, and the next ones
      return true;
    }
    all_well_inside = all_well_inside && fn > 0 && ft1 <= kContactFreeBelow * bound && ft2 <= kContactFreeBelow * bound;
  }
  if (!free_ && all_well_inside) free_ = true;  // sticking again: free from the next step
  return false;
}

void Contacts::tool_wrench(const Model& model, Eigen::Vector3d* f_w, Eigen::Vector3d* m_w) const {
  // The last substep's contacts on the tool's geoms: each one's force acts along its rows through the
  // contact point (see create_joints), f1 on the body of geom 1.
  f_w->setZero();
  m_w->setZero();
  for (size_t i = 0; i < recs_.size(); ++i) {
    const dContactGeom& g = recs_[i].ct.geom;
    const double side = model.is_tool_geom(g.g1) ? 1.0 : model.is_tool_geom(g.g2) ? -1.0 : 0.0;
    if (side == 0.0) continue;
    const Eigen::Vector3d f = side * force(i);
    *f_w += f;
    *m_w += vec3(g.pos).cross(f);
  }
}

void Contacts::add_to(std::vector<ObjectState>* objects) const {
  for (auto& s : *objects) {
    s.force.setZero();
    s.penetration = 0;
  }
  for (const auto& r : recs_) {
    const Eigen::Vector3d f1 = force(static_cast<size_t>(&r - recs_.data()));  // on side a
    auto add = [&](int obj, const Eigen::Vector3d& f, int other) {
      if (obj < 0) return;
      ObjectState& s = (*objects)[static_cast<size_t>(obj)];
      s.in_contact = true;
      s.robot_contact = s.robot_contact || other < 0;
      s.force += f;
      s.penetration = std::max(s.penetration, r.depth);
    };
    add(r.obj_a, f1, r.obj_b);
    add(r.obj_b, -f1, r.obj_a);
  }
}

}  // namespace tao::sim
