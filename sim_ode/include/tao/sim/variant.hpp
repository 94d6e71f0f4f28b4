// variant.hpp — the conditions of a task's trial (issue 15): the scene as written ("nominal"), the in-domain
// randomisation drawn from the seed ("id": the scene's [[task.id]] entries), or that plus the out-of-domain
// perturbation ("ood": its [[task.ood]] entries on top). Applied to the SceneSpec before the world is built, so
// the Sim never knows a variant: it builds what the spec says.
//
// Draw order (so two runs with one seed are identical, and adding sensor noise never shifts a condition): the
// conditions have their own xoshiro256** stream, seeded with seed XOR kConditionStream (the sensor noise and the
// pose noise use the seed itself); one uniform u per [[task.id]] entry, in file order; the entry's value is
// lo + (hi - lo) u, applied to each of its params (times its gain, for add). Then the [[task.ood]] entries in file
// order (no draws). Parameter paths: sim_ode/README.md "Variants".
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "tao/sim/scene.hpp"

namespace tao::sim {

enum class Variant { kNominal = 0, kId = 1, kOod = 2 };

constexpr uint64_t kConditionStream = 0x7461736b5f696421ull;  // "task_id!"

const char* variant_name(Variant v);
// "nominal" | "id" | "ood" -> *out; false for anything else.
bool parse_variant(const std::string& name, Variant* out);

// The scene `sc` under variant v with conditions drawn from `seed`: sc.task.variant and sc.task.conditions
// ("object.pump.z += 0.00731", in draw order) say what was applied. False with a message on a parameter path
// that names nothing, a text value for a number (or the reverse), or a value a parameter cannot take
// ("variant id: object.pump.size[2] = -0.001: must be positive"); *sc is then unspecified.
bool apply_variant(SceneSpec* sc, Variant v, uint64_t seed, std::string* err);

}  // namespace tao::sim
