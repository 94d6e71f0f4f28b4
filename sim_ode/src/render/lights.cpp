// lights.cpp — flicker draws and intensities (lights.hpp).
#include "lights.hpp"

#include <cmath>

#include "tao/sim/rng.hpp"

namespace tao::sim::render {

double Light::factor(double t_s) const {
  if (hz <= 0 || depth <= 0) return 1.0;
  return 1.0 - depth * 0.5 * (1.0 - std::cos(2.0 * M_PI * hz * t_s + phase));
}

std::vector<Light> make_lights(const std::vector<LightSpec>& specs, uint64_t seed) {
  std::vector<LightSpec> s = specs;
  if (s.empty()) {
    LightSpec key;  // LightSpec's defaults: white, from above, a little from the front-left
    LightSpec fill;
    fill.direction = Eigen::Vector3d(-0.2, -0.8, -0.4).normalized();
    fill.diffuse = 0.25;
    fill.ambient = 0.1;
    fill.specular = 0.0;
    s = {key, fill};
  }
  Rng rng(seed ^ kLightStream);
  std::vector<Light> out;
  for (const LightSpec& l : s) {
    Light x;
    x.spec = l;
    if (x.spec.direction.norm() > 0) x.spec.direction.normalize();
    const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
    x.hz = l.flicker_hz[0] + (l.flicker_hz[1] - l.flicker_hz[0]) * u1;
    x.depth = l.flicker_depth[0] + (l.flicker_depth[1] - l.flicker_depth[0]) * u2;
    x.phase = 2.0 * M_PI * u3;
    out.push_back(x);
  }
  return out;
}

void light_states(const std::vector<Light>& lights, double t_s, std::vector<LightState>* out) {
  out->clear();
  for (const Light& l : lights) {
    LightState s{};
    const Eigen::Vector3d p = l.spec.point ? l.spec.xyz : Eigen::Vector3d(-l.spec.direction);
    for (int k = 0; k < 3; ++k) s.pos[k] = static_cast<float>(p[k]);
    s.pos[3] = l.spec.point ? 1.0f : 0.0f;
    const double f = l.factor(t_s);
    for (int k = 0; k < 3; ++k) s.colour[k] = static_cast<float>(l.spec.colour[k] * f);
    s.diffuse = static_cast<float>(l.spec.diffuse);
    s.ambient = static_cast<float>(l.spec.ambient);
    s.specular = static_cast<float>(l.spec.specular);
    out->push_back(s);
  }
}

}  // namespace tao::sim::render
