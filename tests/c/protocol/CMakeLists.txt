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

# Authenticated frames (fj_siphash, fj_secoc) against protocol/vectors/siphash.json and secoc.json,
# which tests/python/test_secoc.py runs against the Python twin; the headers come from this
# directory's secoc_vectors_to_c.py.
set(FJ_SECOC_VECTORS_HEADERS ${FJ_VECTORS_GEN_DIR}/fj_vectors_siphash.h ${FJ_VECTORS_GEN_DIR}/fj_vectors_secoc.h)
add_custom_command(
  OUTPUT ${FJ_SECOC_VECTORS_HEADERS}
  COMMAND ${FJ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/secoc_vectors_to_c.py --out ${FJ_VECTORS_GEN_DIR} ${FJ_VECTORS_DIR}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/secoc_vectors_to_c.py ${FJ_VECTORS_DIR}/siphash.json ${FJ_VECTORS_DIR}/secoc.json
  COMMENT "Generating C test vectors from protocol/vectors/siphash.json and secoc.json"
  VERBATIM)
add_executable(test_fj_secoc test_fj_secoc.c ${FJ_SECOC_VECTORS_HEADERS})
target_link_libraries(test_fj_secoc PRIVATE fj_protocol)
target_include_directories(test_fj_secoc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/.. ${FJ_VECTORS_GEN_DIR})
target_compile_options(test_fj_secoc PRIVATE ${FJ_WARNINGS})
add_test(NAME protocol_test_fj_secoc COMMAND test_fj_secoc)

# The benchmark's AES-128-CMAC (the comparison behind the choice of SipHash, docs/authentication.md)
# against FIPS-197 and RFC 4493.
set(FJ_BENCH_PORT_DIR ${PROJECT_SOURCE_DIR}/firmware/ports/qemu-mps2)
add_executable(test_bench_aes_cmac test_bench_aes_cmac.c ${FJ_BENCH_PORT_DIR}/bench_aes_cmac.c)
target_include_directories(test_bench_aes_cmac PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/.. ${FJ_BENCH_PORT_DIR})
target_compile_options(test_bench_aes_cmac PRIVATE ${FJ_WARNINGS})
add_test(NAME protocol_test_bench_aes_cmac COMMAND test_bench_aes_cmac)
