# firmware/config: TOML (the project's strict reader, common/toml: toml++ 3.3, no exceptions) -> the core's
# params structs, validated.
# Also the shared library the Python binding (firmware/python/tao_firmware, cffi ABI mode) opens: core + kin + config.
add_library(tao_config_obj OBJECT src/config.cpp)
target_include_directories(tao_config_obj PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                 ${PROJECT_SOURCE_DIR}/firmware/core/include
                                                 ${PROJECT_SOURCE_DIR}/firmware/kinematics/include)
target_link_libraries(tao_config_obj PRIVATE tao_toml)
target_compile_options(tao_config_obj PRIVATE -fno-exceptions)
set_target_properties(tao_config_obj PROPERTIES POSITION_INDEPENDENT_CODE ON)
tao_warnings(tao_config_obj)

add_library(tao_config STATIC $<TARGET_OBJECTS:tao_config_obj>)
target_include_directories(tao_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(tao_config PROPERTIES LINKER_LANGUAGE CXX)
target_link_libraries(tao_config PUBLIC tao_core PRIVATE tao_toml)

set(TAO_CONFIG_DIR ${PROJECT_SOURCE_DIR}/config)
if(TARGET tao_kin)
  # core + kin + config in one shared object for cffi
  add_library(tao_core_shared SHARED $<TARGET_OBJECTS:tao_core_obj> $<TARGET_OBJECTS:tao_config_obj>
                                     $<TARGET_OBJECTS:tao_kin_obj>)
  set_target_properties(tao_core_shared PROPERTIES LINKER_LANGUAGE CXX OUTPUT_NAME tao_core)
  target_link_libraries(tao_core_shared PRIVATE tao_toml m)

  # The cffi declarations are generated from the very headers the C code compiles against: preprocess
  # them with empty system headers (cffi knows the stdint types), so nothing is typed twice.
  set(cdef_dir ${CMAKE_BINARY_DIR}/firmware/python)
  set(cdef_src ${PROJECT_SOURCE_DIR}/firmware/python/tao_firmware/cdef_src.h)
  add_custom_command(
    OUTPUT ${cdef_dir}/tao_core_cdef.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${cdef_dir}/sys
    COMMAND ${CMAKE_COMMAND} -E touch ${cdef_dir}/sys/stdint.h ${cdef_dir}/sys/stddef.h
    COMMAND ${CMAKE_C_COMPILER} -E -P -nostdinc -I${cdef_dir}/sys -I${PROJECT_SOURCE_DIR}/firmware/core/include
            -I${PROJECT_SOURCE_DIR}/firmware/kinematics/include -I${CMAKE_CURRENT_SOURCE_DIR}/include ${cdef_src}
            -o ${cdef_dir}/tao_core_cdef.h
    DEPENDS ${cdef_src} ${CMAKE_CURRENT_SOURCE_DIR}/include/tao/config.h
            ${PROJECT_SOURCE_DIR}/firmware/kinematics/include/tao/kin.h
            ${PROJECT_SOURCE_DIR}/firmware/core/include/tao/core.h
            ${PROJECT_SOURCE_DIR}/firmware/core/include/tao/ftcomp.h
            ${PROJECT_SOURCE_DIR}/firmware/core/include/tao/admittance.h
            ${PROJECT_SOURCE_DIR}/firmware/core/include/tao/gate.h
            ${PROJECT_SOURCE_DIR}/firmware/core/include/tao/refproc.h
            ${PROJECT_SOURCE_DIR}/firmware/core/include/tao/safety.h
    COMMENT "cffi declarations from the core headers"
    VERBATIM)
  add_custom_target(tao_core_cdef ALL DEPENDS ${cdef_dir}/tao_core_cdef.h)
  add_dependencies(tao_core_shared tao_core_cdef)

  tao_add_gtest(test_config tests/test_config.cpp tests/test_config_mutation.cpp)
  target_link_libraries(test_config PRIVATE tao_config tao_core tao_kin)
  target_compile_definitions(test_config PRIVATE TAO_CONFIG_DIR="${TAO_CONFIG_DIR}")
endif()
