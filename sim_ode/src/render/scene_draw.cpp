// scene_draw.cpp — the Sim's state as a Frame (scene_draw.hpp).
#include "scene_draw.hpp"

#include <cmath>
#include <cstring>

#include "mesh.hpp"

namespace tao::sim::render {

namespace {

using Affine = Eigen::Affine3d;

Affine affine(const Pose& T) {
  Affine A = Affine::Identity();
  A.linear() = T.linear();
  A.translation() = T.translation();
  return A;
}

// The unit primitive that, scaled, is `s` (mesh.hpp's unit sizes).
void primitive_of(const Shape& s, int* mesh, Eigen::Vector3d* scale) {
  switch (s.type) {
    case ShapeType::kBox:
      *mesh = static_cast<int>(Primitive::kBox);
      *scale = s.size;
      break;
    case ShapeType::kSphere:
      *mesh = static_cast<int>(Primitive::kSphere);
      *scale = Eigen::Vector3d::Constant(s.size.x());
      break;
    case ShapeType::kCylinder:
      *mesh = static_cast<int>(Primitive::kCylinder);
      *scale = Eigen::Vector3d(s.size.x(), s.size.x(), s.size.y());
      break;
  }
}

void set_colour(float out[3], const Eigen::Vector3d& c) {
  for (int k = 0; k < 3; ++k) out[k] = static_cast<float>(c[k]);
}

Pose geom_pose(dGeomID g) {
  const dReal* p = dGeomGetPosition(g);
  const dReal* R = dGeomGetRotation(g);
  Pose T = Pose::Identity();
  for (int i = 0; i < 3; ++i) {
    T.translation()[i] = p[i];
    for (int k = 0; k < 3; ++k) T.linear()(i, k) = R[4 * i + k];
  }
  return T;
}

constexpr int kMaxTexels = 1024;

}  // namespace

bool SceneBuilder::init(const Sim& sim, const std::vector<std::string>& camera_frames, uint64_t seed, std::string* err) {
  robot_.clear();
  camera_links_.clear();
  mesh_files_.clear();
  const SceneSpec& sc = sim.scene();
  if (sim.has_robot()) {
    const Tree& tree = sim.model().tree();
    for (size_t li = 0; li < tree.links.size(); ++li) {
      const Tree::Link& l = tree.links[li];
      std::vector<Visual> vis = l.visuals;
      if (vis.empty())
        for (const Shape& s : l.shapes) vis.push_back(Visual{s, "", Eigen::Vector3d::Ones(), Eigen::Vector3d(-1, -1, -1)});
      for (const Visual& v : vis) {
        LinkVisual lv;
        lv.link = static_cast<int>(li);
        Eigen::Vector3d scale;
        if (v.mesh.empty()) {
          primitive_of(v.shape, &lv.mesh, &scale);
        } else {
          size_t i = 0;
          while (i < mesh_files_.size() && mesh_files_[i] != v.mesh) ++i;
          if (i == mesh_files_.size()) mesh_files_.push_back(v.mesh);
          lv.mesh = static_cast<int>(Primitive::kCount) + static_cast<int>(i);
          scale = v.mesh_scale;
        }
        lv.T_link_mesh = affine(v.shape.T_link_shape) * Eigen::Scaling(scale);
        set_colour(lv.colour, v.rgb.x() >= 0 ? v.rgb : sc.render.default_colour);
        robot_.push_back(lv);
      }
    }
    for (const std::string& f : camera_frames) {
      const int li = tree.link_index(f);
      if (li < 0) {
        if (err) *err = "camera frame '" + f + "' is not a link of the URDF " + sc.robot.urdf;
        return false;
      }
      camera_links_.push_back(li);
    }
  } else if (!camera_frames.empty()) {
    if (err) *err = "the scene has no robot: the cameras' frames are links of its URDF";
    return false;
  }
  lights_ = make_lights(sc.render.lights, seed);
  return true;
}

void SceneBuilder::add(const Eigen::Affine3d& T, int mesh, const float colour[3], Frame* out) const {
  DrawItem d;
  d.mesh = mesh;
  const Eigen::Matrix4f M = T.matrix().cast<float>();
  const Eigen::Matrix3f N = T.linear().inverse().transpose().cast<float>();
  std::memcpy(d.model, M.data(), sizeof d.model);
  std::memcpy(d.normal, N.data(), sizeof d.normal);
  std::memcpy(d.colour, colour, sizeof d.colour);
  out->items.push_back(d);
}

void SceneBuilder::add_geom(const Sim& sim, dGeomID g, Frame* out) {
  if (dGeomIsSpace(g)) {  // a task's sub-space: its geoms
    const dSpaceID s = reinterpret_cast<dSpaceID>(g);
    for (int i = 0; i < dSpaceGetNumGeoms(s); ++i) add_geom(sim, dSpaceGetGeom(s, i), out);
    return;
  }
  const SceneSpec& sc = sim.scene();
  const auto* tag = static_cast<const GeomTag*>(dGeomGetData(g));
  const int object = tag ? tag->object : -1;
  Eigen::Vector3d c = sc.render.default_colour;
  if (object >= 0 && object < static_cast<int>(sc.objects.size())) {
    const ObjectSpec& o = sc.objects[static_cast<size_t>(object)];
    const auto m = sc.render.material_colour.find(o.material);
    if (o.colour.x() >= 0) c = o.colour;
    else if (m != sc.render.material_colour.end()) c = m->second;
  }
  float colour[3];
  set_colour(colour, c);
  const size_t first = out->items.size();
  switch (dGeomGetClass(g)) {
    case dBoxClass: {
      dVector3 len;
      dGeomBoxGetLengths(g, len);
      add(affine(geom_pose(g)) * Eigen::Scaling(Eigen::Vector3d(len[0], len[1], len[2])),
          static_cast<int>(Primitive::kBox), colour, out);
      break;
    }
    case dSphereClass: {
      const double r = dGeomSphereGetRadius(g);
      add(affine(geom_pose(g)) * Eigen::Scaling(r, r, r), static_cast<int>(Primitive::kSphere), colour, out);
      break;
    }
    case dCylinderClass:
    case dCapsuleClass: {  // a capsule: its cylinder and a sphere at each end
      dReal r = 0, l = 0;
      if (dGeomGetClass(g) == dCylinderClass) dGeomCylinderGetParams(g, &r, &l);
      else dGeomCapsuleGetParams(g, &r, &l);
      const Affine T = affine(geom_pose(g));
      add(T * Eigen::Scaling(Eigen::Vector3d(r, r, l)), static_cast<int>(Primitive::kCylinder), colour, out);
      if (dGeomGetClass(g) == dCapsuleClass)
        for (const double end : {-0.5, 0.5})
          add(T * Eigen::Translation3d(0, 0, end * l) * Eigen::Scaling(r, r, r), static_cast<int>(Primitive::kSphere),
              colour, out);
      break;
    }
    case dPlaneClass: {  // a 20 m square of the infinite plane, centred where it passes closest to the origin
      dVector4 p;
      dGeomPlaneGetParams(g, p);
      const Eigen::Vector3d n = Eigen::Vector3d(p[0], p[1], p[2]).normalized();
      Affine T = Affine::Identity();
      T.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n).toRotationMatrix();
      T.translation() = n * (p[3] / Eigen::Vector3d(p[0], p[1], p[2]).norm());
      add(T * Eigen::Scaling(20.0, 20.0, 1.0), static_cast<int>(Primitive::kQuad), colour, out);
      break;
    }
    default:
      ++skipped_geoms_;
  }
  for (size_t i = first; i < out->items.size(); ++i) item_owner_.emplace_back(object, g);
}

void SceneBuilder::apply(const Sim& sim, const ObjectAppearance& a, Frame* out) {
  const bool ok = a.object >= 0 && a.object < static_cast<int>(sim.scene().objects.size()) && a.width >= 1 &&
                  a.height >= 1 && a.width <= kMaxTexels && a.height <= kMaxTexels &&
                  a.rgb.size() == static_cast<size_t>(a.width) * static_cast<size_t>(a.height) * 3 &&
                  static_cast<int>(a.surface) >= 1 && static_cast<int>(a.surface) <= 4;
  bool drawn = false;
  if (ok) {
    const int tex = static_cast<int>(out->textures.size());
    for (size_t i = 0; i < out->items.size(); ++i)
      if (item_owner_[i].first == a.object && (!a.geom || item_owner_[i].second == a.geom)) {
        out->items[i].texture = tex;
        out->items[i].surface = static_cast<int>(a.surface);
        drawn = true;
      }
    if (drawn) {
      out->textures.push_back(Texture{a.width, a.height, out->texels.size()});
      out->texels.insert(out->texels.end(), a.rgb.begin(), a.rgb.end());
    }
  }
  if (!drawn) ++bad_appearance_;  // refused, or it names a geom the cameras do not draw
}

void SceneBuilder::build(const Sim& sim, const std::vector<ObjectAppearance>& extra, Frame* out) {
  const SceneSpec& sc = sim.scene();
  out->cycle = sim.cycle();
  out->utime = std::llround(sim.time_s() * 1e6);
  out->items.clear();
  out->textures.clear();
  out->texels.clear();
  item_owner_.clear();
  if (sim.has_robot()) {
    int link = -1;
    Affine T_world_link = Affine::Identity();
    for (const LinkVisual& v : robot_) {
      if (v.link != link) {  // a link's visuals are consecutive: its pose once
        link = v.link;
        T_world_link = affine(sim.model().link_pose(link));
      }
      add(T_world_link * v.T_link_mesh, v.mesh, v.colour, out);
    }
  }
  if (sc.render.floor) {
    float c[3];
    set_colour(c, sc.render.floor_colour);
    add(Affine(Eigen::Translation3d(0, 0, sc.render.floor_z)) * Eigen::Scaling(20.0, 20.0, 1.0),
        static_cast<int>(Primitive::kQuad), c, out);
  }
  item_owner_.resize(out->items.size(), {-1, nullptr});
  const dSpaceID env = sim.env_space();
  for (int i = 0; env && i < dSpaceGetNumGeoms(env); ++i) add_geom(sim, dSpaceGetGeom(env, i), out);
  task_looks_.clear();
  if (sim.task()) sim.task()->appearance(&task_looks_);
  for (const ObjectAppearance& a : task_looks_) apply(sim, a, out);
  for (const ObjectAppearance& a : extra) apply(sim, a, out);
  light_states(lights_, sim.time_s(), &out->lights);
  out->cameras.clear();
  for (int li : camera_links_) out->cameras.push_back(sim.model().link_pose(li));
  set_colour(out->background, sc.render.background);
}

}  // namespace tao::sim::render
