// task.cpp — the emulator's tasks by name (tao/sim/task.hpp): a scene's [task] name selects one.
#include <string>

#include "tasks.hpp"

namespace tao::sim {

namespace {
struct Entry {
  const char* name;
  std::unique_ptr<Task> (*make)();
};
const Entry kTasks[] = {
    {"pump", make_pump_task},
};
}  // namespace

std::unique_ptr<Task> make_task(const std::string& name) {
  for (const Entry& e : kTasks)
    if (name == e.name) return e.make();
  return nullptr;
}

const std::vector<const char*>& task_names() {
  static const std::vector<const char*> names = [] {
    std::vector<const char*> n;
    for (const Entry& e : kTasks) n.push_back(e.name);
    return n;
  }();
  return names;
}

}  // namespace tao::sim
