# Shared build rules for every component.

option(TAO_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
set(TAO_PYTHON "${CMAKE_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH "Python of the project venv (code generators)")

if(TAO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# The libFuzzer build (`make fuzz`, build/fuzz, clang): every library is compiled with coverage feedback
# (fuzzer-no-link) and ASan + UBSan, so a fuzz target sees the edges of the code under test, not only its own;
# only the fuzz targets link libFuzzer itself (fuzz/CMakeLists.txt).
option(TAO_FUZZ "libFuzzer build: instrument everything for coverage + ASan + UBSan, build the fuzz targets (clang)" OFF)
if(TAO_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang" OR NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TAO_FUZZ needs clang: CC=clang CXX=clang++ (make fuzz does this)")
  endif()
  if(TAO_SANITIZE)
    message(FATAL_ERROR "TAO_FUZZ brings its own sanitizers: leave TAO_SANITIZE off")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
                      -fsanitize-coverage-ignorelist=${CMAKE_SOURCE_DIR}/fuzz/coverage_ignore.txt)
  add_link_options(-fsanitize=address,undefined)
endif()

# -Wall -Wextra -Werror everywhere we own the code (generated code included).
function(tao_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror)
  if(TAO_FUZZ)  # clang's -Wall, not GCC's: sim_ode's Sim keeps two fields it no longer reads (sim.hpp, its owner's)
    target_compile_options(${target} PRIVATE -Wno-unused-private-field)
  endif()
endfunction()

# Firmware code is held to more: implicit conversions and shadowing are bugs on the 1 kHz path.
function(tao_firmware_warnings target)
  tao_warnings(${target})
  target_compile_options(${target} PRIVATE -Wconversion -Wshadow -Wdouble-promotion)
endfunction()

# A GoogleTest program registered with ctest (each TEST becomes a ctest case).
function(tao_add_gtest name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main)
  tao_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

# A benchmark program: built into <build>/bench/, run by `make bench` (never by `make test`).
function(tao_add_bench name)
  add_executable(${name} ${ARGN})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  tao_warnings(${name})
endfunction()

macro(tao_component dir)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    if(TAO_ONLY STREQUAL "" OR "${dir}" IN_LIST TAO_ONLY)
      add_subdirectory(${dir})
    endif()
  endif()
endmacro()
