# host_policy/: the C inference twin of the torch policy (tao_infer, static + shared), its tests and bench.
# The Python package beside this file is the torch side (model/c_backend.py finds libtao_infer.so in <build>/host_policy/).

option(TAO_INFER_NATIVE "Build the inference engine for this machine's CPU (-march=native, FMA contraction)" ON)

add_library(tao_infer_obj OBJECT
  cengine/src/format.c
  cengine/src/load.c
  cengine/src/forward.c
  cengine/src/ops.c
  cengine/src/noise.c)
target_include_directories(tao_infer_obj PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cengine/include)
tao_firmware_warnings(tao_infer_obj)  # held to the firmware's rules: it may run inside the firmware's process
if(NOT CMAKE_BUILD_TYPE STREQUAL "Debug")
  # The hot loops are written to vectorise; -O3 does so (no -ffast-math: no reassociation, results stay defined).
  target_compile_options(tao_infer_obj PRIVATE -O3)
  if(TAO_INFER_NATIVE)
    target_compile_options(tao_infer_obj PRIVATE -march=native -mprefer-vector-width=256 -ffp-contract=fast)
  endif()
endif()

add_library(tao_infer_static STATIC $<TARGET_OBJECTS:tao_infer_obj>)
set_target_properties(tao_infer_static PROPERTIES OUTPUT_NAME tao_infer)
add_library(tao_infer SHARED $<TARGET_OBJECTS:tao_infer_obj>)
foreach(t tao_infer_static tao_infer)
  target_include_directories(${t} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cengine/include)
  target_link_libraries(${t} PUBLIC m)
endforeach()

# Test fixtures: tiny random-weight files of every fusion, written at build time by the real torch-side writer.
set(TAO_INFER_FIXTURES ${CMAKE_CURRENT_BINARY_DIR}/fixtures)
set(fixture_files)
foreach(v noforce ffilm depost fvlmoe)
  list(APPEND fixture_files ${TAO_INFER_FIXTURES}/tiny/${v}.taow)
endforeach()
list(APPEND fixture_files ${TAO_INFER_FIXTURES}/default_ffilm.taow)
file(GLOB policy_py CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/model/*.py)
# PYTHONPATH: this source tree's host_policy, whichever checkout the venv's editable install points at.
add_custom_command(
  OUTPUT ${fixture_files}
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_SOURCE_DIR} ${TAO_PYTHON} -m host_policy.model.fixtures ${TAO_INFER_FIXTURES}
  DEPENDS ${policy_py}
  COMMENT "host_policy: writing tiny weight-file fixtures"
  VERBATIM)
add_custom_target(tao_infer_fixtures ALL DEPENDS ${fixture_files})

tao_add_gtest(tao_infer_test cengine/tests/test_infer.cc)
target_link_libraries(tao_infer_test PRIVATE tao_infer_static)
target_compile_definitions(tao_infer_test PRIVATE TAO_INFER_FIXTURES="${TAO_INFER_FIXTURES}")
add_dependencies(tao_infer_test tao_infer_fixtures)

tao_add_bench(bench_infer cengine/bench/bench_infer.c)
target_link_libraries(bench_infer PRIVATE tao_infer_static)
target_compile_definitions(bench_infer PRIVATE TAO_INFER_FIXTURES="${TAO_INFER_FIXTURES}")
add_dependencies(bench_infer tao_infer_fixtures)
