// model.cpp — URDF tree -> ODE bodies and joints (see model.hpp for the rules).
#include "tao/sim/model.hpp"

#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <sstream>

namespace tao::sim {

namespace {

Pose from_urdf(const urdf::Pose& p) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}

bool fail(std::string* err, const std::string& msg) {
  if (err) *err = msg;
  return false;
}

// A URDF <visual> as plain data; a mesh's file name relative to the URDF's folder (or file://) made absolute.
Visual visual_from_urdf(const urdf::Visual& v, const std::string& urdf_dir) {
  Visual out;
  out.shape.T_link_shape = from_urdf(v.origin);
  switch (v.geometry->type) {
    case urdf::Geometry::BOX: {
      const auto& b = static_cast<const urdf::Box&>(*v.geometry);
      out.shape.type = ShapeType::kBox;
      out.shape.size = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
      break;
    }
    case urdf::Geometry::SPHERE:
      out.shape.type = ShapeType::kSphere;
      out.shape.size.x() = static_cast<const urdf::Sphere&>(*v.geometry).radius;
      break;
    case urdf::Geometry::CYLINDER: {
      const auto& c = static_cast<const urdf::Cylinder&>(*v.geometry);
      out.shape.type = ShapeType::kCylinder;
      out.shape.size = Eigen::Vector3d(c.radius, c.length, 0);
      break;
    }
    case urdf::Geometry::MESH: {
      const auto& m = static_cast<const urdf::Mesh&>(*v.geometry);
      std::string f = m.filename;
      if (f.rfind("file://", 0) == 0) f = f.substr(7);
      out.mesh = (f.empty() || f[0] == '/' || f.find("://") != std::string::npos) ? f : urdf_dir + "/" + f;
      out.mesh_scale = Eigen::Vector3d(m.scale.x, m.scale.y, m.scale.z);
      break;
    }
  }
  if (v.material && v.material->color.a > 0)
    out.rgb = Eigen::Vector3d(v.material->color.r, v.material->color.g, v.material->color.b);
  return out;
}

// Pose of a joint's child frame in its parent for joint value q.
Pose joint_transform(const Tree::Joint& j, double q) {
  Pose T = j.origin;
  if (j.type == JointType::kRevolute) T.rotate(Eigen::AngleAxisd(q, j.axis));
  if (j.type == JointType::kPrismatic) T.translate(q * j.axis);
  return T;
}

}  // namespace

Pose pose_from_xyz_rpy(const double xyz[3], const double rpy[3]) {
  Pose T = Pose::Identity();
  // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), fixed axes.
  T.linear() = (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
  return T;
}

void pose_to_ode(const Pose& T, dReal pos[3], dMatrix3 R) {
  for (int i = 0; i < 3; ++i) {
    pos[i] = T.translation()[i];
    for (int k = 0; k < 3; ++k) R[4 * i + k] = T.linear()(i, k);
    R[4 * i + 3] = 0;
  }
}

Pose pose_from_body(dBodyID b) {
  const dReal* p = dBodyGetPosition(b);
  const dReal* R = dBodyGetRotation(b);
  Pose T = Pose::Identity();
  for (int i = 0; i < 3; ++i) {
    T.translation()[i] = p[i];
    for (int k = 0; k < 3; ++k) T.linear()(i, k) = R[4 * i + k];
  }
  return T;
}

Inertial combine_inertials(const std::vector<std::pair<Pose, Inertial>>& parts) {
  Inertial out;
  for (const auto& [T, in] : parts) {
    out.mass += in.mass;
    out.com += in.mass * (T * in.com);
  }
  if (out.mass <= 0) return out;
  out.com /= out.mass;
  for (const auto& [T, in] : parts) {
    // Rotate into the common frame, then parallel-axis shift to the common CoM.
    const Eigen::Matrix3d R = T.linear();
    const Eigen::Vector3d d = T * in.com - out.com;
    out.inertia += R * in.inertia * R.transpose() +
                   in.mass * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
  }
  return out;
}

int Tree::link_index(const std::string& name) const {
  for (size_t i = 0; i < links.size(); ++i)
    if (links[i].name == name) return static_cast<int>(i);
  return -1;
}

int Tree::joint_index(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

bool Tree::load(const std::string& urdf_path, std::string* err) {
  std::ifstream f(urdf_path);
  if (!f) return fail(err, "cannot open URDF '" + urdf_path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  urdf::ModelInterfaceSharedPtr m = urdf::parseURDF(ss.str());
  if (!m || !m->getRoot()) return fail(err, "URDF '" + urdf_path + "' does not parse");
  *this = Tree{};
  const size_t slash = urdf_path.find_last_of('/');
  const std::string urdf_dir = slash == std::string::npos ? "." : urdf_path.substr(0, slash);
  // Depth-first from the root, children in the parser's (name-sorted, hence stable) order.
  std::function<void(const urdf::LinkConstSharedPtr&, int)> add = [&](const urdf::LinkConstSharedPtr& l, int pj) {
    Link link;
    link.name = l->name;
    link.parent_joint = pj;
    if (l->inertial) {
      const Pose T = from_urdf(l->inertial->origin);
      Inertial in;
      in.mass = l->inertial->mass;
      in.com = T.translation();
      Eigen::Matrix3d I;
      I << l->inertial->ixx, l->inertial->ixy, l->inertial->ixz, l->inertial->ixy, l->inertial->iyy, l->inertial->iyz,
          l->inertial->ixz, l->inertial->iyz, l->inertial->izz;
      in.inertia = T.linear() * I * T.linear().transpose();
      link.inertial = in;
    }
    for (const auto& c : l->collision_array) {
      if (!c || !c->geometry) continue;
      Shape s;
      s.T_link_shape = from_urdf(c->origin);
      switch (c->geometry->type) {
        case urdf::Geometry::BOX: {
          auto b = std::static_pointer_cast<urdf::Box>(c->geometry);
          s.type = ShapeType::kBox;
          s.size = Eigen::Vector3d(b->dim.x, b->dim.y, b->dim.z);
          break;
        }
        case urdf::Geometry::SPHERE:
          s.type = ShapeType::kSphere;
          s.size.x() = std::static_pointer_cast<urdf::Sphere>(c->geometry)->radius;
          break;
        case urdf::Geometry::CYLINDER: {
          auto cy = std::static_pointer_cast<urdf::Cylinder>(c->geometry);
          s.type = ShapeType::kCylinder;
          s.size = Eigen::Vector3d(cy->radius, cy->length, 0);
          break;
        }
        default:
          ++skipped_meshes;
          continue;
      }
      link.shapes.push_back(s);
    }
    for (const auto& v : l->visual_array)
      if (v && v->geometry) link.visuals.push_back(visual_from_urdf(*v, urdf_dir));
    const int li = static_cast<int>(links.size());
    links.push_back(link);
    if (pj >= 0) joints[static_cast<size_t>(pj)].child = li;
    for (const auto& uj : l->child_joints) {
      Joint j;
      j.name = uj->name;
      j.parent = li;
      j.origin = from_urdf(uj->parent_to_joint_origin_transform);
      j.axis = Eigen::Vector3d(uj->axis.x, uj->axis.y, uj->axis.z);
      switch (uj->type) {
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
          j.type = JointType::kRevolute;
          break;
        case urdf::Joint::PRISMATIC:
          j.type = JointType::kPrismatic;
          break;
        default:
          j.type = JointType::kFixed;
      }
      if (j.type != JointType::kFixed) {
        if (j.axis.norm() < 1e-9) j.axis = Eigen::Vector3d::UnitX();  // urdfdom's default
        j.axis.normalize();
      }
      if (uj->limits) {
        j.lower = uj->limits->lower;
        j.upper = uj->limits->upper;
        j.effort = uj->limits->effort;
        j.velocity = uj->limits->velocity;
      }
      const int ji = static_cast<int>(joints.size());
      joints.push_back(j);
      add(m->getLink(uj->child_link_name), ji);
    }
  };
  add(m->getRoot(), -1);
  root = 0;
  return true;
}

bool Tree::graft(const Tree& tool, const std::string& prefix, std::string* err) {
  if (tool.links.empty()) return fail(err, "tool URDF has no links");
  const int mount = link_index(prefix + tool.links[0].name);
  if (mount < 0) return fail(err, "tool root link '" + prefix + tool.links[0].name + "' is not a link of the robot");
  const int link_off = static_cast<int>(links.size()) - 1;  // tool link i > 0 lands at link_off + i
  const int joint_off = static_cast<int>(joints.size());
  auto map_link = [&](int i) { return i == 0 ? mount : i + link_off; };
  for (size_t i = 1; i < tool.links.size(); ++i) {
    Link l = tool.links[i];
    l.name = prefix + l.name;
    l.parent_joint += joint_off;
    links.push_back(l);
  }
  for (const auto& tj : tool.joints) {
    Joint j = tj;
    j.name = prefix + j.name;
    j.parent = map_link(tj.parent);
    j.child = map_link(tj.child);
    joints.push_back(j);
  }
  skipped_meshes += tool.skipped_meshes;
  return true;
}

std::vector<Pose> Model::fk(const std::vector<double>& q, const std::vector<double>& fingers) const {
  std::vector<double> qj(tree_.joints.size(), 0.0);
  for (const auto& [name, v] : opt_.locked) {
    const int j = tree_.joint_index(name);
    if (j >= 0) qj[static_cast<size_t>(j)] = v;
  }
  for (size_t i = 0; i < act_.size() && i < q.size(); ++i) qj[static_cast<size_t>(act_[i].tree_joint)] = q[i];
  for (size_t i = 0; i < fingers_.size() && i < fingers.size(); ++i)
    qj[static_cast<size_t>(fingers_[i].tree_joint)] = fingers[i];
  std::vector<Pose> T(tree_.links.size(), Pose::Identity());
  // Links are stored parents-first (depth-first load, grafts appended after their mount).
  for (size_t li = 0; li < tree_.links.size(); ++li) {
    const int pj = tree_.links[li].parent_joint;
    if (pj < 0) {
      T[li] = opt_.T_world_base;
      continue;
    }
    const auto& j = tree_.joints[static_cast<size_t>(pj)];
    T[li] = T[static_cast<size_t>(j.parent)] * joint_transform(j, qj[static_cast<size_t>(pj)]);
  }
  return T;
}

bool Model::build(dWorldID world, dSpaceID space, const Tree& tree, const ModelOptions& opt, std::string* err) {
  tree_ = tree;
  opt_ = opt;
  const size_t nl = tree_.links.size();
  // Which joints split bodies: the actuated ones and a gripper's fingers.
  std::vector<int> act_of_joint(tree_.joints.size(), -1);
  act_.clear();
  act_.reserve(opt.actuated.size());  // feedback structs must not move once ODE points at them
  fingers_.clear();
  fingers_.reserve(opt.fingers.size());
  for (const auto& name : opt.actuated) {
    const int j = tree_.joint_index(name);
    if (j < 0) return fail(err, "actuated joint '" + name + "' not in the URDF");
    if (tree_.joints[static_cast<size_t>(j)].type == JointType::kFixed)
      return fail(err, "actuated joint '" + name + "' is fixed in the URDF");
    act_of_joint[static_cast<size_t>(j)] = static_cast<int>(act_.size());
    ActJoint a;
    a.tree_joint = j;
    act_.push_back(a);
  }
  for (const auto& name : opt.fingers) {
    const int j = tree_.joint_index(name);
    if (j < 0) return fail(err, "finger joint '" + name + "' not in the URDF");
    if (tree_.joints[static_cast<size_t>(j)].type != JointType::kPrismatic || act_of_joint[static_cast<size_t>(j)] >= 0)
      return fail(err, "finger joint '" + name + "' must be a prismatic joint that is not an arm joint");
    act_of_joint[static_cast<size_t>(j)] = static_cast<int>(opt.actuated.size() + fingers_.size());
    ActJoint a;
    a.tree_joint = j;
    fingers_.push_back(a);
  }
  int ft = -1;
  if (!opt.ft_joint.empty()) {
    ft = tree_.joint_index(opt.ft_joint);
    if (ft < 0) return fail(err, "F/T joint '" + opt.ft_joint + "' not in the URDF");
    if (tree_.joints[static_cast<size_t>(ft)].type != JointType::kFixed)
      return fail(err, "F/T joint '" + opt.ft_joint + "' must be a fixed joint");
  }
  for (const auto& [name, v] : opt.locked)
    if (tree_.joint_index(name) < 0) return fail(err, "locked joint '" + name + "' not in the URDF");

  // Group links into bodies. Body 0 is the static root.
  T_world_link0_ = fk(std::vector<double>(act_.size(), 0.0));
  bodies_.assign(1, Body{});
  bodies_[0].root_link = tree_.root;
  link_body_.assign(nl, 0);
  std::vector<char> beyond_ft(nl, 0);  // the tool side: the F/T joint's child and everything below it
  const bool ft_body = ft >= 0 && opt.ft_model == FtModel::kJointFeedback;
  for (size_t li = 0; li < nl; ++li) {  // links come parent first (Tree::load, graft)
    const int pj = tree_.links[li].parent_joint;
    if (pj < 0) continue;
    const auto& j = tree_.joints[static_cast<size_t>(pj)];
    beyond_ft[li] = pj == ft || beyond_ft[static_cast<size_t>(j.parent)];
    if (act_of_joint[static_cast<size_t>(pj)] >= 0 || (pj == ft && ft_body)) {
      Body b;
      b.root_link = static_cast<int>(li);
      link_body_[li] = static_cast<int>(bodies_.size());
      bodies_.push_back(b);
    } else {
      link_body_[li] = link_body_[static_cast<size_t>(j.parent)];
    }
  }
  // Mass properties per body, in the root link's orientation; the body origin sits at the CoM.
  T_body_link_.assign(nl, Pose::Identity());
  for (size_t bi = 0; bi < bodies_.size(); ++bi) {
    const Pose T_w_root = T_world_link0_[static_cast<size_t>(bodies_[bi].root_link)];
    std::vector<std::pair<Pose, Inertial>> parts;
    for (size_t li = 0; li < nl; ++li)
      if (link_body_[li] == static_cast<int>(bi))
        parts.emplace_back(T_w_root.inverse() * T_world_link0_[li], tree_.links[li].inertial);
    const Inertial in = combine_inertials(parts);
    bodies_[bi].mass = in.mass;
    Pose T_w_body = T_w_root;
    if (bi > 0) {
      if (in.mass <= 0)
        return fail(err, "moving body at link '" + tree_.links[static_cast<size_t>(bodies_[bi].root_link)].name +
                             "' has no mass in the URDF");
      T_w_body.translation() = T_w_root * in.com;
      dBodyID b = dBodyCreate(world);
      dMass m;
      dMassSetZero(&m);
      dMassSetParameters(&m, in.mass, 0, 0, 0, in.inertia(0, 0), in.inertia(1, 1), in.inertia(2, 2), in.inertia(0, 1),
                         in.inertia(0, 2), in.inertia(1, 2));
      if (!dMassCheck(&m)) return fail(err, "inertia of body at '" + tree_.links[static_cast<size_t>(bodies_[bi].root_link)].name + "' is not physical");
      dBodySetMass(b, &m);
      dReal pos[3];
      dMatrix3 R;
      pose_to_ode(T_w_body, pos, R);
      dBodySetPosition(b, pos[0], pos[1], pos[2]);
      dBodySetRotation(b, R);
      bodies_[bi].body = b;
    }
    for (size_t li = 0; li < nl; ++li)
      if (link_body_[li] == static_cast<int>(bi)) T_body_link_[li] = T_w_body.inverse() * T_world_link0_[li];
  }
  // Collision primitives: on their body, or static in the world for the torso.
  geoms_.clear();
  geom_is_tool_.clear();
  geom_finger_.clear();
  std::vector<int> finger_of_body(bodies_.size(), -1);
  for (size_t f = 0; f < fingers_.size(); ++f)
    finger_of_body[static_cast<size_t>(link_body_[static_cast<size_t>(tree_.joints[static_cast<size_t>(fingers_[f].tree_joint)].child)])] =
        static_cast<int>(f);
  for (size_t li = 0; li < nl; ++li) {
    for (const auto& s : tree_.links[li].shapes) {
      dGeomID g = nullptr;
      if (s.type == ShapeType::kBox) g = dCreateBox(space, s.size.x(), s.size.y(), s.size.z());
      if (s.type == ShapeType::kSphere) g = dCreateSphere(space, s.size.x());
      if (s.type == ShapeType::kCylinder) g = dCreateCylinder(space, s.size.x(), s.size.y());
      dGeomSetCategoryBits(g, opt.robot_category);
      dGeomSetCollideBits(g, opt.robot_collides);
      const Body& b = bodies_[static_cast<size_t>(link_body_[li])];
      dReal pos[3];
      dMatrix3 R;
      if (b.body) {
        dGeomSetBody(g, b.body);
        pose_to_ode(T_body_link_[li] * s.T_link_shape, pos, R);
        dGeomSetOffsetPosition(g, pos[0], pos[1], pos[2]);
        dGeomSetOffsetRotation(g, R);
      } else {
        pose_to_ode(T_world_link0_[li] * s.T_link_shape, pos, R);
        dGeomSetPosition(g, pos[0], pos[1], pos[2]);
        dGeomSetRotation(g, R);
      }
      geoms_.push_back(g);
      geom_is_tool_.push_back(beyond_ft[li]);
      geom_finger_.push_back(finger_of_body[static_cast<size_t>(link_body_[li])]);
    }
  }
  // Joints, at the q = 0 build pose (ODE takes it as the zero of each joint).
  for (auto& a : act_) create_joint(world, &a);
  for (auto& a : fingers_) create_joint(world, &a);
  ft_joint_ = nullptr;
  ft_link_ = -1;
  if (ft >= 0) {
    const auto& j = tree_.joints[static_cast<size_t>(ft)];
    const int ft_link = opt.ft_frame_link.empty() ? j.child : tree_.link_index(opt.ft_frame_link);
    if (ft_link < 0) return fail(err, "F/T frame link '" + opt.ft_frame_link + "' not in the URDF");
    ft_parent_body_ = link_body_[static_cast<size_t>(j.parent)];
    ft_child_body_ = link_body_[static_cast<size_t>(j.child)];
    if (ft_parent_body_ == 0 || ft_child_body_ == 0)
      return fail(err, "F/T joint '" + opt.ft_joint + "' must connect two moving bodies");
    ft_link_ = ft_link;
    if (ft_body) {
      ft_joint_ = dJointCreateFixed(world, nullptr);
      dJointAttach(ft_joint_, bodies_[static_cast<size_t>(ft_parent_body_)].body, bodies_[static_cast<size_t>(ft_child_body_)].body);
      dJointSetFixed(ft_joint_);
      dJointSetFeedback(ft_joint_, &ft_feedback_);
    }
    // What the sensor carries: every link of the tool side, in the sensor frame (at q = 0: a gripper's fingers
    // closed, symmetric), and per body in the body's frame: the tool part of the F/T body, and (Newton-Euler) the
    // tool-side bodies of their own (fingers), each with its own acceleration.
    std::vector<std::pair<Pose, Inertial>> in_sensor, in_body;
    const Pose T_w_s = T_world_link0_[static_cast<size_t>(ft_link_)];
    const int ne_body = ft_body ? -1 : ft_parent_body_;
    ft_pieces_.clear();
    for (size_t li = 0; li < nl; ++li)
      if (beyond_ft[li]) {
        in_sensor.emplace_back(T_w_s.inverse() * T_world_link0_[li], tree_.links[li].inertial);
        if (link_body_[li] == ne_body) in_body.emplace_back(T_body_link_[li], tree_.links[li].inertial);
      }
    for (size_t bi = 1; ne_body > 0 && bi < bodies_.size(); ++bi) {
      if (static_cast<int>(bi) == ne_body || !beyond_ft[static_cast<size_t>(bodies_[bi].root_link)]) continue;
      std::vector<std::pair<Pose, Inertial>> parts;
      for (size_t li = 0; li < nl; ++li)
        if (link_body_[li] == static_cast<int>(bi)) parts.emplace_back(T_body_link_[li], tree_.links[li].inertial);
      ToolPiece piece;
      piece.body = static_cast<int>(bi);
      piece.in_body = combine_inertials(parts);
      ft_pieces_.push_back(piece);
    }
    tool_inertial_sensor_ = combine_inertials(in_sensor);
    tool_inertial_body_ = combine_inertials(in_body);
    dVector3 g;
    dWorldGetGravity(world, g);
    gravity_w_ = Eigen::Vector3d(g[0], g[1], g[2]);
  }
  return true;
}

void Model::create_joint(dWorldID world, ActJoint* a) {
  const auto& j = tree_.joints[static_cast<size_t>(a->tree_joint)];
  a->child_body = link_body_[static_cast<size_t>(j.child)];
  a->parent_body = link_body_[static_cast<size_t>(j.parent)];
  dBodyID bc = bodies_[static_cast<size_t>(a->child_body)].body;
  dBodyID bp = bodies_[static_cast<size_t>(a->parent_body)].body;
  const Pose& Tj = T_world_link0_[static_cast<size_t>(j.child)];
  const Eigen::Vector3d ax = Tj.linear() * j.axis;
  const Eigen::Vector3d an = Tj.translation();
  if (j.type == JointType::kRevolute) {
    a->joint = dJointCreateHinge(world, nullptr);
    dJointAttach(a->joint, bc, bp);
    dJointSetHingeAnchor(a->joint, an.x(), an.y(), an.z());
    dJointSetHingeAxis(a->joint, ax.x(), ax.y(), ax.z());
    if (j.upper > j.lower) {
      // ODE needs stops inside [-pi, pi] for hinges; set hi first so lo <= hi holds at every call.
      dJointSetHingeParam(a->joint, dParamHiStop, std::min(j.upper, M_PI));
      dJointSetHingeParam(a->joint, dParamLoStop, std::max(j.lower, -M_PI));
    }
  } else {
    a->joint = dJointCreateSlider(world, nullptr);
    dJointAttach(a->joint, bc, bp);
    dJointSetSliderAxis(a->joint, ax.x(), ax.y(), ax.z());
    if (j.upper > j.lower) {
      dJointSetSliderParam(a->joint, dParamHiStop, j.upper);
      dJointSetSliderParam(a->joint, dParamLoStop, j.lower);
    }
  }
  dJointSetFeedback(a->joint, &a->feedback);
}

double Model::joint_position(const ActJoint& a) {
  return dJointGetType(a.joint) == dJointTypeHinge ? dJointGetHingeAngle(a.joint) : dJointGetSliderPosition(a.joint);
}

double Model::joint_rate(const ActJoint& a) {
  return dJointGetType(a.joint) == dJointTypeHinge ? dJointGetHingeAngleRate(a.joint)
                                                   : dJointGetSliderPositionRate(a.joint);
}

void Model::capture_joint_frames() {
  for (auto* joints : {&act_, &fingers_})
    for (auto& a : *joints) {
      dVector3 ax, an{0, 0, 0, 0};
      if (dJointGetType(a.joint) == dJointTypeHinge) {
        dJointGetHingeAxis(a.joint, ax);
        dJointGetHingeAnchor(a.joint, an);
      } else {
        dJointGetSliderAxis(a.joint, ax);
      }
      const dReal* p = dBodyGetPosition(dJointGetBody(a.joint, 0));
      a.axis = Eigen::Vector3d(ax[0], ax[1], ax[2]);
      a.anchor = Eigen::Vector3d(an[0], an[1], an[2]);
      a.p_child = Eigen::Vector3d(p[0], p[1], p[2]);
    }
  if (has_ft() && !ft_joint_) {
    const dBodyID b = bodies_[static_cast<size_t>(ft_parent_body_)].body;
    const dReal* v = dBodyGetLinearVel(b);
    const dReal* w = dBodyGetAngularVel(b);
    ft_body_pose0_ = pose_from_body(b);
    ft_body_v0_ = Eigen::Vector3d(v[0], v[1], v[2]);
    ft_body_w0_ = Eigen::Vector3d(w[0], w[1], w[2]);
    for (auto& piece : ft_pieces_) {
      const dBodyID pb = bodies_[static_cast<size_t>(piece.body)].body;
      const dReal* pv = dBodyGetLinearVel(pb);
      const dReal* pw = dBodyGetAngularVel(pb);
      piece.pose0 = pose_from_body(pb);
      piece.v0 = Eigen::Vector3d(pv[0], pv[1], pv[2]);
      piece.w0 = Eigen::Vector3d(pw[0], pw[1], pw[2]);
    }
  }
}

double Model::joint_effort(const ActJoint& a) {
  const Eigen::Vector3d f(a.feedback.f1[0], a.feedback.f1[1], a.feedback.f1[2]);
  if (dJointGetType(a.joint) == dJointTypeHinge) {
    // t1 is about body 1's CoM; move it to the anchor, keep the axial part (constraint torques are normal to it).
    const Eigen::Vector3d t(a.feedback.t1[0], a.feedback.t1[1], a.feedback.t1[2]);
    return a.axis.dot(t - (a.anchor - a.p_child).cross(f));
  }
  return a.axis.dot(f);
}

void Model::set_configuration(const std::vector<double>& q, const std::vector<double>& fingers) {
  const std::vector<Pose> T = fk(q, fingers);
  for (size_t bi = 1; bi < bodies_.size(); ++bi) {
    const int rl = bodies_[bi].root_link;
    const Pose T_w_body = T[static_cast<size_t>(rl)] * T_body_link_[static_cast<size_t>(rl)].inverse();
    dReal pos[3];
    dMatrix3 R;
    pose_to_ode(T_w_body, pos, R);
    dBodySetPosition(bodies_[bi].body, pos[0], pos[1], pos[2]);
    dBodySetRotation(bodies_[bi].body, R);
    dBodySetLinearVel(bodies_[bi].body, 0, 0, 0);
    dBodySetAngularVel(bodies_[bi].body, 0, 0, 0);
  }
}

Pose Model::link_pose(int link) const {
  const Body& b = bodies_[static_cast<size_t>(link_body_[static_cast<size_t>(link)])];
  if (!b.body) return T_world_link0_[static_cast<size_t>(link)];
  return pose_from_body(b.body) * T_body_link_[static_cast<size_t>(link)];
}

void Model::ft_wrench(const Eigen::Vector3d& f_contact_w, const Eigen::Vector3d& m_contact_w, double h_s,
                      double w[6]) const {
  Eigen::Vector3d f, tau_s_w;  // on link 7 from the tool side [N], its moment about the sensor origin [Nm]
  Pose T_w_s;
  if (ft_joint_) {
    // Body 1 of the F/T joint is link 7's body: f1/t1 are what the tool side applies to it, t1 about its CoM.
    f = Eigen::Vector3d(ft_feedback_.f1[0], ft_feedback_.f1[1], ft_feedback_.f1[2]);
    const Eigen::Vector3d t(ft_feedback_.t1[0], ft_feedback_.t1[1], ft_feedback_.t1[2]);
    T_w_s = link_pose(ft_link_);
    const Eigen::Vector3d p_b = pose_from_body(bodies_[static_cast<size_t>(ft_parent_body_)].body).translation();
    tau_s_w = t + (p_b - T_w_s.translation()).cross(f);
  } else {
    // The step's accelerations of link 7's body (ODE's own velocity update, so exactly the ones its forces
    // produced), carried to the tool's CoM c by rigid-body kinematics at the step's starting pose.
    const dBodyID b = bodies_[static_cast<size_t>(ft_parent_body_)].body;
    const dReal* v1 = dBodyGetLinearVel(b);
    const dReal* w1 = dBodyGetAngularVel(b);
    const Eigen::Vector3d a_b = (Eigen::Vector3d(v1[0], v1[1], v1[2]) - ft_body_v0_) / h_s;
    const Eigen::Vector3d alpha = (Eigen::Vector3d(w1[0], w1[1], w1[2]) - ft_body_w0_) / h_s;
    const Eigen::Vector3d& om = ft_body_w0_;
    const Eigen::Matrix3d& R = ft_body_pose0_.linear();
    const Inertial& tool = tool_inertial_body_;
    const Eigen::Vector3d r = R * tool.com;  // body CoM -> tool CoM, world
    const Eigen::Vector3d c = ft_body_pose0_.translation() + r;
    const Eigen::Vector3d a_c = a_b + alpha.cross(r) + om.cross(om.cross(r));
    const Eigen::Matrix3d I_c = R * tool.inertia * R.transpose();
    // Newton-Euler of the tool side: m a_c = m g + F_contact + F_link7, I_c alpha + w x I_c w = moments
    // about c of the contacts and of link 7. The sensor reads what the tool applies to link 7: -F_link7.
    Eigen::Vector3d f_link7 = tool.mass * (a_c - gravity_w_) - f_contact_w;
    Eigen::Vector3d m_link7_c = I_c * alpha + om.cross(I_c * om) - (m_contact_w - c.cross(f_contact_w));
    for (const ToolPiece& piece : ft_pieces_) {
      // A finger: the same equations for its own body and its own step accelerations, summed about c (the
      // slider between it and the housing is internal to the tool side and drops out).
      const dBodyID pb = bodies_[static_cast<size_t>(piece.body)].body;
      const dReal* pv = dBodyGetLinearVel(pb);
      const dReal* pw = dBodyGetAngularVel(pb);
      const Eigen::Vector3d ap = (Eigen::Vector3d(pv[0], pv[1], pv[2]) - piece.v0) / h_s;
      const Eigen::Vector3d alp = (Eigen::Vector3d(pw[0], pw[1], pw[2]) - piece.w0) / h_s;
      const Eigen::Matrix3d& Rp = piece.pose0.linear();
      const Eigen::Vector3d rp = Rp * piece.in_body.com;
      const Eigen::Vector3d cp = piece.pose0.translation() + rp;
      const Eigen::Vector3d a_cp = ap + alp.cross(rp) + piece.w0.cross(piece.w0.cross(rp));
      const Eigen::Matrix3d I_cp = Rp * piece.in_body.inertia * Rp.transpose();
      const Eigen::Vector3d f_p = piece.in_body.mass * (a_cp - gravity_w_);
      f_link7 += f_p;
      m_link7_c += (cp - c).cross(f_p) + I_cp * alp + piece.w0.cross(I_cp * piece.w0);
    }
    T_w_s = ft_body_pose0_ * T_body_link_[static_cast<size_t>(ft_link_)];
    f = -f_link7;
    tau_s_w = -(m_link7_c + (c - T_w_s.translation()).cross(f_link7));
  }
  const Eigen::Vector3d f_s = T_w_s.linear().transpose() * f;
  const Eigen::Vector3d tau_s = T_w_s.linear().transpose() * tau_s_w;
  for (int i = 0; i < 3; ++i) {
    w[i] = f_s[i];
    w[3 + i] = tau_s[i];
  }
}

bool Model::is_tool_geom(dGeomID g) const {
  for (size_t i = 0; i < geoms_.size(); ++i)
    if (geoms_[i] == g) return geom_is_tool_[i] != 0;
  return false;
}

int Model::finger_of_geom(dGeomID g) const {
  for (size_t i = 0; i < geoms_.size(); ++i)
    if (geoms_[i] == g) return geom_finger_[i];
  return -1;
}

dBodyID Model::tool_body() const {
  return ft_link_ < 0 ? nullptr : bodies_[static_cast<size_t>(ft_child_body_)].body;
}

bool Model::is_robot_geom(dGeomID g) const { return std::find(geoms_.begin(), geoms_.end(), g) != geoms_.end(); }

double Model::total_moving_mass() const {
  double m = 0;
  for (size_t i = 1; i < bodies_.size(); ++i) m += bodies_[i].mass;
  return m;
}

}  // namespace tao::sim
