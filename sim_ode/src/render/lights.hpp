// lights.hpp — the scene's lights over time (scene.hpp LightSpec): each light's flicker drawn once from the seed,
// its intensity at a simulated time. The draw is the renderer's own generator, Rng(seed ^ kLightStream), so the
// physics' random stream (sensor noise, pose noise) is the same with cameras on or off. Draw order: per light in
// file order, three uniforms u1, u2, u3 whatever the light: hz = lo + (hi - lo) u1, depth = lo + (hi - lo) u2,
// phase = 2 pi u3.
#pragma once
#include <cstdint>
#include <vector>

#include "frame.hpp"
#include "tao/sim/scene.hpp"

namespace tao::sim::render {

constexpr uint64_t kLightStream = 0x52454e4445524c54ull;  // "RENDERLT"

struct Light {
  LightSpec spec;
  double hz = 0, depth = 0, phase = 0;  // the flicker this seed drew
  // f(t) in [1 - depth, 1]: the intensity factor at time t [s] (scene.hpp LightSpec).
  double factor(double t_s) const;
};

// The scene's lights with their draws; no [[light]]: a key light from above and in front of the robot, and a
// dimmer fill light from its left.
std::vector<Light> make_lights(const std::vector<LightSpec>& specs, uint64_t seed);
// Their state at time t [s], for the shader.
void light_states(const std::vector<Light>& lights, double t_s, std::vector<LightState>* out);

}  // namespace tao::sim::render
