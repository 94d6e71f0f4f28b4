# firmware/io: everything of the firmware that touches the world — LCM (own thread, lock-free handoff),
# the real-time clock, the record log, CAN (through can_proto) — and the firmware binary tao_firmware.
find_package(Threads REQUIRED)

add_library(tao_io STATIC src/io_chunk.c src/io_chunk_lcm.c src/io_rt.c src/io_lcm.c src/io_replay_read.c
                           src/io_operator.c)
target_include_directories(tao_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# the chunk the io thread receives is the core's own struct, checked by the core's own function (refproc)
target_link_libraries(tao_io PUBLIC tao_core tao_lcmtypes Threads::Threads m)
tao_firmware_warnings(tao_io)

# The firmware binary needs the core (and its config loader) and the CAN layer.
set(TAO_FIRMWARE_DEPS tao_core tao_config tao_can tao_kin)
set(have_all_deps ON)
foreach(dep ${TAO_FIRMWARE_DEPS})
  if(NOT TARGET ${dep})
    set(have_all_deps OFF)
    message(STATUS "firmware/io: ${dep} not built yet; tao_firmware is skipped")
  endif()
endforeach()
if(have_all_deps AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/../main.c)
  execute_process(COMMAND git describe --always --dirty WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                  OUTPUT_VARIABLE tao_git OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  add_library(tao_io_bus STATIC src/io_bus.c src/io_fw.c src/io_cycle.c src/io_drivers.c src/io_publish.c
                                 src/io_reports.c src/io_config.c src/io_replay_fields.c)
  target_link_libraries(tao_io_bus PUBLIC tao_io tao_core tao_config tao_can tao_kin)
  target_compile_definitions(tao_io_bus PRIVATE TAO_FIRMWARE_VERSION="${tao_git}")
  tao_firmware_warnings(tao_io_bus)
  add_executable(tao_firmware ../main.c)
  target_link_libraries(tao_firmware PRIVATE tao_io_bus)
  tao_firmware_warnings(tao_firmware)
  add_executable(tao_replay src/replay_main.c)
  target_link_libraries(tao_replay PRIVATE tao_io_bus)
  tao_firmware_warnings(tao_replay)
  set_target_properties(tao_firmware tao_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/firmware)
  tao_add_gtest(tao_io_fw_tests tests/test_io_fw.cpp tests/test_io_gains.cpp)
  target_link_libraries(tao_io_fw_tests PRIVATE tao_io_bus)
  target_compile_definitions(tao_io_fw_tests PRIVATE TAO_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()

if(BUILD_TESTING OR NOT DEFINED BUILD_TESTING)
  tao_add_gtest(tao_io_tests tests/test_io_chunk.cpp tests/test_io_spsc.cpp tests/test_io_rt.cpp tests/spsc_shim.c)
  target_link_libraries(tao_io_tests PRIVATE tao_io)
endif()

tao_add_bench(bench_io_rt bench/bench_io_rt.c)
target_link_libraries(bench_io_rt PRIVATE tao_io)
# The anchor of the chunk latency figures in bench_hil.py (it runs this first; run_bench.sh skips it).
tao_add_bench(bench_lcm_rtt bench/bench_lcm_rtt.c)
target_link_libraries(bench_lcm_rtt PRIVATE tao_io)
