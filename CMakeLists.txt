# TAO-Force HIL: one CMake project for every native component. The top-level Makefile drives it;
# components are added when their folder has a CMakeLists.txt (TAO_ONLY narrows the set for work on one part).
cmake_minimum_required(VERSION 3.25)
project(tao_force_hil LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(tao)

enable_testing()
find_package(GTest REQUIRED)
include(GoogleTest)

# Libraries shared by several components (common/README.md): configured in every build, TAO_ONLY or not.
add_subdirectory(common)

# Components in dependency order. A folder without CMakeLists.txt is simply not built yet.
set(TAO_ONLY "" CACHE STRING "If set, build only these components (e.g. \"lcmtypes;firmware\")")
foreach(component lcmtypes can_proto firmware sim_ode host_policy tools fuzz)
  tao_component(${component})
endforeach()
