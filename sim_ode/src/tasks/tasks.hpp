// tasks.hpp — one factory per task file of this folder (registered by name in task.cpp).
#pragma once
#include <memory>

#include "tao/sim/task.hpp"

namespace tao::sim {

std::unique_ptr<Task> make_pump_task();  // pump.cpp: Pressing Pump Head
std::unique_ptr<Task> make_wipe_task();  // wipe.cpp: Wiping Whiteboard Marks
std::unique_ptr<Task> make_blind_box_task();  // blind_box.cpp: Blind Box Sorting

}  // namespace tao::sim
