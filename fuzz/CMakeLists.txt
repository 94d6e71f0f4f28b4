# fuzz/: a coverage-guided libFuzzer target for every parser that takes outside bytes (fuzz/README.md).
# Each target is one LLVMFuzzerTestOneInput in targets/, built two ways:
#   - fuzz_<name>_replay in every build: the entry point driven by replay_main.c; the ctest fuzz_corpus_<name> runs
#     every committed corpus file and crash reproducer through it once (release and ASan+UBSan in `make test`:
#     the committed inputs are regression tests, no fuzzing there).
#   - fuzz_<name> with TAO_FUZZ (build/fuzz, clang; `make fuzz`): linked with libFuzzer; the libraries under
#     test are instrumented too (cmake/tao.cmake), so coverage is the parser's, not only the harness's.
set(TAO_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set(TAO_FUZZ_CRASHES ${CMAKE_CURRENT_SOURCE_DIR}/crashes)
set(TAO_FUZZ_ALL)

function(tao_fuzz_target name source)
  set(replay fuzz_${name}_replay)
  add_executable(${replay} targets/${source} replay_main.c)
  add_test(NAME fuzz_corpus_${name} COMMAND ${replay} ${TAO_FUZZ_CORPUS}/${name} ${TAO_FUZZ_CRASHES}/${name})
  set_tests_properties(fuzz_corpus_${name} PROPERTIES TIMEOUT 300)
  set(exes ${replay})
  if(TAO_FUZZ)
    add_executable(fuzz_${name} targets/${source})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    list(APPEND exes fuzz_${name})
  endif()
  foreach(exe ${exes})
    target_link_libraries(${exe} PRIVATE ${ARGN})
    target_compile_definitions(${exe} PRIVATE TAO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    tao_warnings(${exe})
  endforeach()
  set(TAO_FUZZ_ALL ${TAO_FUZZ_ALL} ${exes} PARENT_SCOPE)
endfunction()

if(TARGET tao_can)
  tao_fuzz_target(can_frames can_frames.c tao_can)
  tao_fuzz_target(can_udp can_udp.c tao_can)
endif()
if(TARGET tao_infer_static)
  tao_fuzz_target(weights weights.c tao_infer_static)
endif()
if(TARGET tao_config AND TARGET tao_kin)
  tao_fuzz_target(config config.cpp tao_config tao_core tao_kin)
endif()
if(TARGET tao_sim_core)
  tao_fuzz_target(scene scene.cpp tao_sim_core)
endif()
if(TARGET tao_io AND TARGET tao_lcmtypes)
  tao_fuzz_target(lcm_chunk lcm_chunk.c tao_io tao_lcmtypes)
  tao_fuzz_target(lcm_operator lcm_operator.c tao_io tao_lcmtypes)
  tao_fuzz_target(lcm_gains lcm_gains.c tao_io tao_lcmtypes)
endif()

# `cmake --build build/fuzz --target fuzz_targets` builds the targets and only what they link.
add_custom_target(fuzz_targets DEPENDS ${TAO_FUZZ_ALL})
