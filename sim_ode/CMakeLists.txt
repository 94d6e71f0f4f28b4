# sim_ode: the ODE emulator of the G1 arm. Library tao_sim_core (physics, actuators, F/T sensor, contacts, scenes,
# tasks), the binary tao_sim (robot side of the CAN bus, lockstep / real-time clock, LCM ground truth), tests, bench.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)            # Debian's libode-dev: double precision
# Debian's urdfdom (liburdfdom-dev), by path: the Pinocchio wheel in .venv brings its own urdfdom CMake config,
# and which one find_package(urdfdom) returned would depend on which component configured first.
find_path(TAO_URDFDOM_INCLUDE urdf_parser/urdf_parser.h PATHS /usr/include NO_DEFAULT_PATH REQUIRED)
find_library(TAO_URDFDOM_MODEL urdfdom_model PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE} NO_DEFAULT_PATH REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_library(tao_sim_core STATIC
  src/model.cpp
  src/contact.cpp
  src/servo.cpp
  src/gripper.cpp
  src/ft_sensor.cpp
  src/scene.cpp
  src/sim.cpp
  src/variant.cpp
  src/tasks/task.cpp
  src/tasks/pump.cpp
  src/tasks/wipe.cpp
  src/tasks/cucumber.cpp
  src/tasks/peel.cpp
  src/tasks/cut.cpp
  src/tasks/blind_box.cpp)
target_include_directories(tao_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(tao_sim_core SYSTEM PRIVATE ${TAO_URDFDOM_INCLUDE})
# dDOUBLE explicitly: the package's pkg-config carries no flag, its precision.h defaults to double.
target_compile_definitions(tao_sim_core PUBLIC dDOUBLE)
# Scene files are read with the project's strict TOML reader (common/toml), as the firmware's config is.
target_link_libraries(tao_sim_core PUBLIC PkgConfig::ODE Eigen3::Eigen PRIVATE tao_toml ${TAO_URDFDOM_MODEL})
tao_warnings(tao_sim_core)

# The cameras (src/render: EGL context, scene drawing, cameras; sim_ode/README.md "Cameras"): OpenGL through
# libglvnd (libOpenGL + libEGL), headless, the GPU's driver or Mesa's llvmpipe.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
add_library(tao_sim_render STATIC
  src/render/gl_context.cpp
  src/render/mesh.cpp
  src/render/lights.cpp
  src/render/scene_draw.cpp
  src/render/renderer.cpp
  src/render/camera_spec.cpp
  src/render/cameras.cpp)
target_link_libraries(tao_sim_render PUBLIC tao_sim_core PRIVATE tao_toml OpenGL::OpenGL OpenGL::EGL Threads::Threads)
tao_warnings(tao_sim_render)

# tao_render: a scene's cameras at its initial state (and after N held periods), as PPM files: for people and
# for the tests' projection oracle.
add_executable(tao_render src/render/tao_render.cpp)
target_link_libraries(tao_render PRIVATE tao_sim_render)
tao_warnings(tao_render)

set(TAO_SIM_SCENES ${CMAKE_CURRENT_SOURCE_DIR}/scenes)

foreach(t physics robot scene ft_sensor ft_model task variant wipe cucumber gripper)
  tao_add_gtest(tao_sim_${t}_test tests/${t}_test.cpp)
  target_link_libraries(tao_sim_${t}_test PRIVATE tao_sim_core)
  target_compile_definitions(tao_sim_${t}_test PRIVATE TAO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()
tao_add_gtest(tao_sim_render_test tests/render_test.cpp)
target_link_libraries(tao_sim_render_test PRIVATE tao_sim_render)
target_include_directories(tao_sim_render_test PRIVATE src/render)
target_compile_definitions(tao_sim_render_test PRIVATE TAO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The robot side of the bus and the binary need can_proto's tao_can (and LCM for ground truth).
if(TARGET tao_can AND TARGET tao_lcmtypes)
  add_library(tao_sim_bus STATIC src/robot_bus.cpp src/runner.cpp)
  target_link_libraries(tao_sim_bus PUBLIC tao_sim_core tao_can)
  tao_warnings(tao_sim_bus)

  add_executable(tao_sim src/main.cpp)
  target_link_libraries(tao_sim PRIVATE tao_sim_bus tao_sim_render tao_lcmtypes)
  # --task NAME finds sim_ode/scenes/tasks/NAME.toml of this source tree.
  target_compile_definitions(tao_sim PRIVATE TAO_SIM_SCENES_DIR="${TAO_SIM_SCENES}")
  tao_warnings(tao_sim)

  tao_add_gtest(tao_sim_bus_test tests/bus_test.cpp)
  target_link_libraries(tao_sim_bus_test PRIVATE tao_sim_bus Threads::Threads)
  target_compile_definitions(tao_sim_bus_test PRIVATE TAO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
else()
  message(STATUS "sim_ode: tao_can or tao_lcmtypes missing: building the physics core only (no tao_sim binary)")
endif()

if(TARGET tao_sim_bus)
  tao_add_bench(bench_sim bench/bench_sim.cpp)
  target_link_libraries(bench_sim PRIVATE tao_sim_bus Threads::Threads)
  target_compile_definitions(bench_sim PRIVATE TAO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  tao_add_bench(bench_render bench/bench_render.cpp)
  target_link_libraries(bench_render PRIVATE tao_sim_bus tao_sim_render Threads::Threads)
  target_compile_definitions(bench_render PRIVATE TAO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
