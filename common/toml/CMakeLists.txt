# common/toml: tao_toml, the strict TOML reader (tao/strict_toml.hpp) under the firmware config loader
# (firmware/config) and the emulator's scene files (sim_ode). toml++ 3.3 (header-only), no exceptions.
find_path(TOMLPP_INCLUDE_DIR toml++/toml.h REQUIRED)

add_library(tao_toml STATIC src/strict_toml.cpp)
target_include_directories(tao_toml PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(tao_toml SYSTEM PUBLIC ${TOMLPP_INCLUDE_DIR})
target_compile_options(tao_toml PRIVATE -fno-exceptions)
tao_warnings(tao_toml)

tao_add_gtest(strict_toml_test tests/strict_toml_test.cpp)
target_link_libraries(strict_toml_test PRIVATE tao_toml)
