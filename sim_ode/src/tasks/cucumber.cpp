// cucumber.cpp — the peel and cut tasks' cucumber (cucumber.hpp).
#include "cucumber.hpp"

#include <algorithm>
#include <cmath>

namespace tao::sim {

void decide(TaskOutcome* out, TaskOutcome::Status status, const char* code, const std::string& reason, bool final) {
  out->status = status;
  out->code = code;
  out->reason = reason;
  out->final = final;
}

bool Cucumber::build(int object, const ObjectSpec& spec, const Pose& at, ObjectBuilder* b, bool robot_passes,
                     const char* task, std::string* err) {
  if (spec.kind != ObjectKind::kCucumber || index >= 0 || !spec.fixed) {
    if (err) *err = "object '" + spec.name + "': the " + task + " task runs one fixed object of kind cucumber";
    return false;
  }
  index = object;
  name = spec.name;
  pose = at;
  radius = spec.size.x();
  length = spec.size.y();
  geom = dCreateCylinder(b->space(), radius, length);  // ODE's cylinder: its axis is the geom's z
  b->place(geom, nullptr, at);  // static: held on the board (the other hand, a clamp)
  if (robot_passes) {
    dGeomSetCategoryBits(geom, kCategoryTask);
    dGeomSetCollideBits(geom, ~kCategoryRobot);
  }
  b->geom = geom;
  return true;
}

Eigen::Vector3d Cucumber::up() const {
  const Eigen::Vector3d a = axis();
  Eigen::Vector3d u = Eigen::Vector3d::UnitZ() - a.z() * a;
  if (u.norm() < 1e-9) u = pose.linear().col(0);  // standing on end: any direction across
  return u.normalized();
}

Eigen::Vector3d Cucumber::radial(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - centre();
  const Eigen::Vector3d r = d - d.dot(axis()) * axis();
  return r.norm() > 1e-12 ? Eigen::Vector3d(r.normalized()) : up();
}

double Cucumber::angle(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d l = pose.linear().transpose() * (p - centre());
  const double a = std::atan2(l.y(), l.x());
  return a < 0 ? a + 2 * M_PI : a;
}

void Cucumber::appearance(const SkinTexture& t, std::vector<ObjectAppearance>* out) const {
  if (index < 0 || t.w <= 0 || t.h <= 0) return;
  ObjectAppearance a;
  a.object = index;
  a.geom = geom;
  a.surface = ObjectAppearance::Surface::kSide;
  a.width = t.w;
  a.height = t.h;
  a.rgb = t.rgb;
  out->push_back(std::move(a));
}

void SkinTexture::reset(int width, int height, const double skin_rgb[3]) {
  w = width;
  h = height;
  rgb.resize(static_cast<size_t>(3 * w * h));
  for (int i = 0; i < w * h; ++i)
    for (int k = 0; k < 3; ++k) rgb[static_cast<size_t>(3 * i + k)] = static_cast<uint8_t>(std::lround(skin_rgb[k]));
}

void SkinTexture::set(int col, int row, const double c[3]) {
  col = ((col % w) + w) % w;  // around the axis: wraps
  if (row < 0 || row >= h) return;
  for (int k = 0; k < 3; ++k) rgb[static_cast<size_t>(3 * (row * w + col) + k)] = static_cast<uint8_t>(std::lround(c[k]));
}

void SkinTexture::paint(double a0, double a1, double s0, double s1, double length, const double c[3]) {
  if (w <= 0 || h <= 0 || !(length > 0)) return;
  const int r0 = static_cast<int>(std::floor((std::min(s0, s1) / length + 0.5) * h));
  const int r1 = static_cast<int>(std::floor((std::max(s0, s1) / length + 0.5) * h));
  const double da = 2 * M_PI / w;
  const int c0 = static_cast<int>(std::floor(std::min(a0, a1) / da));
  const int c1 = static_cast<int>(std::floor(std::max(a0, a1) / da));
  for (int row = std::max(r0, 0); row <= std::min(r1, h - 1); ++row)
    for (int col = c0; col <= std::min(c1, c0 + w - 1); ++col) set(col, row, c);
}

}  // namespace tao::sim
