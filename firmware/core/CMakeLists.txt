# firmware/core: the pure C11 control core, one file per stage (ftcomp, admittance, gate, refproc, safety) and
# the cycle (core.c). No I/O, no clock, no heap after init, no global mutable state.
set(TAO_CORE_SOURCES src/ftcomp.c src/admittance.c src/gate.c src/refproc.c src/safety.c src/gains.c src/gripper.c src/core.c)

add_library(tao_core_obj OBJECT ${TAO_CORE_SOURCES})
target_include_directories(tao_core_obj PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                               ${PROJECT_SOURCE_DIR}/firmware/kinematics/include)
set_target_properties(tao_core_obj PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON POSITION_INDEPENDENT_CODE ON)
tao_firmware_warnings(tao_core_obj)
# Bit-identical results need IEEE arithmetic exactly as written: no fused multiply-add contraction.
target_compile_options(tao_core_obj PRIVATE -ffp-contract=off)

add_library(tao_core STATIC $<TARGET_OBJECTS:tao_core_obj>)
target_include_directories(tao_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           ${PROJECT_SOURCE_DIR}/firmware/kinematics/include)
set_target_properties(tao_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(tao_core PUBLIC m)

# Stage tests on the Cartesian law alone need no kinematics; the cycle tests link tao_kin.
tao_add_gtest(test_core_stages tests/test_admittance.cpp tests/test_gate.cpp tests/test_ftcomp.cpp
              tests/test_refproc.cpp tests/test_safety_limit.cpp tests/test_gains.cpp tests/test_gripper.cpp)
target_link_libraries(test_core_stages PRIVATE tao_core)
if(TARGET tao_kin)
  target_link_libraries(tao_core PUBLIC tao_kin)
  target_link_libraries(test_core_stages PRIVATE tao_kin)
  # helpers shared by the cycle tests and the bench (default config through the loader, a contact plane world)
  add_library(tao_core_testutil STATIC tests/core_test_util.cpp tests/alloc_count.c)
  target_include_directories(tao_core_testutil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  target_link_libraries(tao_core_testutil PUBLIC tao_config tao_core tao_kin)
  target_compile_definitions(tao_core_testutil PRIVATE TAO_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
  tao_warnings(tao_core_testutil)
  tao_add_gtest(test_core_cycle tests/test_core_cycle.cpp)
  target_link_libraries(test_core_cycle PRIVATE tao_core_testutil)
  # the allocation counter interposes malloc (release) or uses ASan's allocator hooks (ASan build)
  tao_add_gtest(test_core_alloc tests/test_core_alloc.cpp)
  target_link_libraries(test_core_alloc PRIVATE tao_core_testutil)
  if(NOT TAO_SANITIZE)
    tao_add_bench(bench_core bench/bench_core.cpp)
    target_link_libraries(bench_core PRIVATE tao_core_testutil)
  endif()
endif()
