# can_proto: the G1 arm's CAN FD protocol. The DBC is the single source of truth: the C codec (cantools), the
# message table (gen_table.py) and the word-wise pack/unpack (gen_words.py) are generated from it at build time
# into the build tree, never committed.
set(TAO_CAN_DBC ${CMAKE_CURRENT_SOURCE_DIR}/g1_arm.dbc)
set(TAO_CAN_GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)

add_custom_command(
  OUTPUT ${TAO_CAN_GEN}/g1_arm.c ${TAO_CAN_GEN}/g1_arm.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TAO_CAN_GEN}
  # --use-round: physical -> raw rounds to nearest like cantools' Python encoder (byte-identical frames).
  COMMAND ${TAO_PYTHON} -m cantools generate_c_source --use-round -o ${TAO_CAN_GEN} ${TAO_CAN_DBC}
  DEPENDS ${TAO_CAN_DBC}
  COMMENT "cantools: C codec from g1_arm.dbc"
  VERBATIM)
# Our generators from the DBC: <script> <dbc> <out dir> writes OUTPUTS (gen_words.py imports gen_table.py).
function(tao_can_generate script what)
  set(outputs ${ARGN})
  list(TRANSFORM outputs PREPEND ${TAO_CAN_GEN}/)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${TAO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${TAO_CAN_DBC} ${TAO_CAN_GEN}
    DEPENDS ${TAO_CAN_DBC} ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${CMAKE_CURRENT_SOURCE_DIR}/gen_table.py
    COMMENT "${script}: ${what} from g1_arm.dbc"
    VERBATIM)
endfunction()
tao_can_generate(gen_table.py "message table" tao_can_table.c tao_can_table.h)
tao_can_generate(gen_words.py "word-wise pack/unpack" tao_can_words.h tao_can_words_oracle.h)
add_custom_command(
  OUTPUT ${TAO_CAN_GEN}/tao_can_crc_table.h
  COMMAND ${TAO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gen_crc_table.py ${TAO_CAN_GEN}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gen_crc_table.py
  COMMENT "gen_crc_table.py: E2E CRC slicing tables"
  VERBATIM)

# Generated code: the project's warnings, not the firmware's -Wconversion (cantools' casts are its own).
# g1_arm.c is listed (so it is generated first) but compiled inside src/msg.c, where its per-signal functions
# inline into the message layer.
set_source_files_properties(${TAO_CAN_GEN}/g1_arm.c PROPERTIES HEADER_FILE_ONLY ON)
add_library(tao_can_codec OBJECT ${TAO_CAN_GEN}/g1_arm.c ${TAO_CAN_GEN}/tao_can_table.c ${TAO_CAN_GEN}/tao_can_crc_table.h
  ${TAO_CAN_GEN}/tao_can_words.h ${TAO_CAN_GEN}/tao_can_words_oracle.h)
target_include_directories(tao_can_codec PUBLIC ${TAO_CAN_GEN})
tao_warnings(tao_can_codec)

add_library(tao_can STATIC
  src/e2e.c
  src/msg.c
  src/transport.c
  src/transport_udp.c
  src/transport_socketcan.c
  $<TARGET_OBJECTS:tao_can_codec>)
target_include_directories(tao_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${TAO_CAN_GEN})
target_link_libraries(tao_can PUBLIC m)
set_target_properties(tao_can PROPERTIES POSITION_INDEPENDENT_CODE ON)
tao_firmware_warnings(tao_can)
add_dependencies(tao_can tao_can_codec)
# PIC code may not inline its own global functions (ELF interposition) unless told: the generated codec's
# per-signal functions must inline into msg.c. Nothing interposes this library's symbols.
set(TAO_CAN_NO_INTERPOSE -fno-semantic-interposition)
target_compile_options(tao_can PRIVATE ${TAO_CAN_NO_INTERPOSE})

# Shared library for Python (cffi/ctypes in tests and tools): same objects.
add_library(tao_can_shared SHARED $<TARGET_OBJECTS:tao_can_codec> src/e2e.c src/msg.c src/transport.c
  src/transport_udp.c src/transport_socketcan.c)
target_include_directories(tao_can_shared PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${TAO_CAN_GEN})
target_link_libraries(tao_can_shared PUBLIC m)
set_target_properties(tao_can_shared PROPERTIES OUTPUT_NAME tao_can)
tao_firmware_warnings(tao_can_shared)
target_compile_options(tao_can_shared PRIVATE ${TAO_CAN_NO_INTERPOSE})

add_subdirectory(tests)
add_subdirectory(bench)
