# firmware/kinematics: FK, Jacobian, DLS/position IK of one G1 arm (C++17, fixed-size Eigen) behind tao/kin.h.
# Every arm number is generated from the URDF at build time (gen_kin_table.py); the composed robot+tool URDFs
# for Pinocchio/ODE are generated too (urdf/compose.py). Nothing generated is committed.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

get_filename_component(TAO_URDF_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../urdf ABSOLUTE)
set(TAO_URDF_ROBOT ${TAO_URDF_DIR}/g1_dual_arm.urdf)
set(TAO_KIN_TOOLS gripper peeler eraser knife)
set(tool_urdfs "")
foreach(tool ${TAO_KIN_TOOLS})
  list(APPEND tool_urdfs ${TAO_URDF_DIR}/tools/${tool}.urdf)
endforeach()

# --- generated kinematics table -------------------------------------------------------------------------
set(kin_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_command(
  OUTPUT ${kin_gen_dir}/tao_kin_table.h
  COMMAND ${TAO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gen_kin_table.py --robot ${TAO_URDF_ROBOT}
          --tools ${TAO_URDF_DIR}/tools -o ${kin_gen_dir}/tao_kin_table.h
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gen_kin_table.py ${TAO_URDF_ROBOT} ${tool_urdfs}
  COMMENT "kinematics table from the URDF"
  VERBATIM)

# --- the specialised FK + Jacobian walk per arm x tool (straight-line C++, read by src/kin.cpp) ------------
add_custom_command(
  OUTPUT ${kin_gen_dir}/tao_kin_walk.h
  COMMAND ${TAO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gen_kin_walk.py --robot ${TAO_URDF_ROBOT}
          --tools ${TAO_URDF_DIR}/tools -o ${kin_gen_dir}/tao_kin_walk.h
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gen_kin_walk.py ${CMAKE_CURRENT_SOURCE_DIR}/gen_kin_table.py
          ${TAO_URDF_ROBOT} ${tool_urdfs}
  COMMENT "specialised kinematics walk from the URDF"
  VERBATIM)

# --- composed robot + tool URDFs (same tool on both arms) into <build>/urdf/ ---------------------------------
set(composed "")
foreach(tool none ${TAO_KIN_TOOLS})
  set(out ${CMAKE_BINARY_DIR}/urdf/g1_dual_arm_${tool}.urdf)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/urdf
    COMMAND ${TAO_PYTHON} ${TAO_URDF_DIR}/compose.py --robot ${TAO_URDF_ROBOT} --right ${tool} --left ${tool} -o ${out}
    DEPENDS ${TAO_URDF_DIR}/compose.py ${TAO_URDF_ROBOT} ${tool_urdfs}
    COMMENT "compose URDF with ${tool}"
    VERBATIM)
  list(APPEND composed ${out})
endforeach()
add_custom_target(tao_urdf_composed ALL DEPENDS ${composed})

# --- the library: one object set, a static (PIC) and a shared (cffi tests) flavour ----------------------
add_library(tao_kin_obj OBJECT src/kin.cpp ${kin_gen_dir}/tao_kin_table.h ${kin_gen_dir}/tao_kin_walk.h)
target_include_directories(tao_kin_obj PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${kin_gen_dir})
target_link_libraries(tao_kin_obj PRIVATE Eigen3::Eigen)
# EIGEN_NO_MALLOC: any Eigen heap allocation in this code aborts (fixed-size only, checked at run time too).
target_compile_definitions(tao_kin_obj PRIVATE EIGEN_NO_MALLOC EIGEN_MPL2_ONLY)
target_compile_options(tao_kin_obj PRIVATE -fno-exceptions -fno-rtti)
set_target_properties(tao_kin_obj PROPERTIES POSITION_INDEPENDENT_CODE ON)
tao_firmware_warnings(tao_kin_obj)

add_library(tao_kin STATIC $<TARGET_OBJECTS:tao_kin_obj>)
target_include_directories(tao_kin PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(tao_kin PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE CXX)
target_link_libraries(tao_kin PUBLIC m)

add_library(tao_kin_shared SHARED $<TARGET_OBJECTS:tao_kin_obj>)
target_include_directories(tao_kin_shared PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(tao_kin_shared PROPERTIES LINKER_LANGUAGE CXX)
target_link_libraries(tao_kin_shared PUBLIC m)
add_dependencies(tao_kin_shared tao_urdf_composed)  # the Python tests read both

# --- tests (ctest, release and ASan+UBSan) ------------------------------------------------------------------
tao_add_gtest(test_kin tests/test_kin_fk.cpp tests/test_kin_walk.cpp tests/test_kin_dls.cpp tests/test_kin_ik.cpp tests/test_kin_alloc.cpp
              tests/test_kin_input.cpp)
target_link_libraries(test_kin PRIVATE tao_kin Eigen3::Eigen)
target_include_directories(test_kin PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests)
# Unoptimised Eigen under ASan is ~50x slower than release (the suite took 7 min at -O0); -O1 keeps every
# ASan/UBSan check (the level the sanitizer docs recommend) and brings it to seconds.
if(TAO_SANITIZE)
  target_compile_options(tao_kin_obj PRIVATE -O1)
  target_compile_options(test_kin PRIVATE -O1)
endif()

# --- benchmark vs Pinocchio's C++ (release only; Pinocchio from the venv's cmeel prefix) --------------------
if(NOT TAO_SANITIZE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_kin.cpp)
  get_filename_component(_venv ${TAO_PYTHON} DIRECTORY)  # <venv>/bin
  file(GLOB _cmeel_prefix LIST_DIRECTORIES true ${_venv}/../lib/python3*/site-packages/cmeel.prefix)
  set(TAO_PINOCCHIO_PREFIX "${_cmeel_prefix}" CACHE PATH "prefix holding Pinocchio's CMake config (cmeel)")
  # Pinocchio's config finds its own dependencies (Boost, urdfdom, coal) in the same prefix.
  set(_saved_prefix_path ${CMAKE_PREFIX_PATH})
  list(APPEND CMAKE_PREFIX_PATH ${TAO_PINOCCHIO_PREFIX})
  set(Boost_NO_WARN_NEW_VERSIONS ON)  # the prefix ships Boost 1.90, newer than CMake 3.25 knows
  if(EXISTS ${TAO_PINOCCHIO_PREFIX}/lib/cmake/pinocchio/pinocchioConfig.cmake)
    find_package(pinocchio CONFIG QUIET PATHS ${TAO_PINOCCHIO_PREFIX} NO_DEFAULT_PATH)
  endif()
  set(CMAKE_PREFIX_PATH ${_saved_prefix_path})
  tao_add_bench(bench_kin bench/bench_kin.cpp)
  target_link_libraries(bench_kin PRIVATE tao_kin Eigen3::Eigen)
  target_compile_definitions(bench_kin PRIVATE TAO_URDF_COMPOSED_DIR="${CMAKE_BINARY_DIR}/urdf")
  target_compile_options(bench_kin PRIVATE -g0)  # Pinocchio templates: debug info costs ~30 % of the compile
  add_dependencies(bench_kin tao_urdf_composed)
  if(pinocchio_FOUND)
    target_link_libraries(bench_kin PRIVATE pinocchio::pinocchio)
    target_compile_definitions(bench_kin PRIVATE TAO_HAVE_PINOCCHIO=1)
    set_target_properties(bench_kin PROPERTIES BUILD_RPATH "${TAO_PINOCCHIO_PREFIX}/lib")
  else()
    message(STATUS "kinematics bench: Pinocchio C++ not found, bench runs without the Pinocchio column")
  endif()
endif()
