# Protocol tests (owned by the protocol work): the C codec against protocol/vectors/*.json,
# which tests/python/test_protocol.py runs against the Python codec too.
if(NOT TARGET fj_protocol)
  message(STATUS "protocol tests skipped: fj_protocol not built")
  return()
endif()

set(FJ_VECTORS_DIR ${PROJECT_SOURCE_DIR}/protocol/vectors)
set(FJ_VECTORS_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(FJ_VECTORS_HEADERS
  ${FJ_VECTORS_GEN_DIR}/fj_vectors_frames.h
  ${FJ_VECTORS_GEN_DIR}/fj_vectors_e2e.h
  ${FJ_VECTORS_GEN_DIR}/fj_vectors_unwrap.h)
add_custom_command(
  OUTPUT ${FJ_VECTORS_HEADERS}
  COMMAND ${FJ_PYTHON} ${PROJECT_SOURCE_DIR}/protocol/tools/vectors_to_c.py
          --out ${FJ_VECTORS_GEN_DIR} ${FJ_VECTORS_DIR}
  DEPENDS ${PROJECT_SOURCE_DIR}/protocol/tools/vectors_to_c.py
          ${PROJECT_SOURCE_DIR}/protocol/tools/make_dbc.py
          ${FJ_VECTORS_DIR}/frames.json ${FJ_VECTORS_DIR}/e2e.json ${FJ_VECTORS_DIR}/unwrap.json
  COMMENT "Generating C test vectors from protocol/vectors"
  VERBATIM)

foreach(t test_fj_e2e test_fj_unwrap test_fj_proto)
  add_executable(${t} ${t}.c ${FJ_VECTORS_HEADERS})
  target_link_libraries(${t} PRIVATE fj_protocol)
  target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/.. ${FJ_VECTORS_GEN_DIR})
  target_compile_options(${t} PRIVATE ${FJ_WARNINGS})
  if(FJ_LIBM)
    target_link_libraries(${t} PRIVATE ${FJ_LIBM})
  endif()
  add_test(NAME protocol_${t} COMMAND ${t})
endforeach()

# The checked-in DBC is what the generator writes, and cantools loads it strictly.
add_test(NAME protocol_dbc_up_to_date
         COMMAND ${FJ_PYTHON} ${PROJECT_SOURCE_DIR}/protocol/tools/make_dbc.py --check)
# The committed C tables and headers and the enumerations of emulator/flexjoint/can/protocol.py are
# what protocol/tools/gen_proto.py makes of the same table (it cannot drift).
add_test(NAME protocol_generated_up_to_date
         COMMAND ${FJ_PYTHON} ${PROJECT_SOURCE_DIR}/protocol/tools/gen_proto.py --check)
