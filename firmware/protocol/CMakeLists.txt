# The CAN protocol codec library (fj_protocol): E2E protection, count unwrapping, and the frame
# codec whose bit packing is generated from protocol/flexjoint.dbc at build time by
# `cantools generate_c_source --no-floating-point-numbers --use-float` (no double anywhere; the
# float scaling is ours, in fj_proto.c). Generated files go to the build directory only.
# Host tools: a Python 3 with cantools (pip install cantools). Pick one with -DFJ_PYTHON=...

set(FJ_DBC ${PROJECT_SOURCE_DIR}/protocol/flexjoint.dbc)
set(FJ_PROTO_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)

# The DBC is part of an installed Python package (flexjoint.can.protocol looks there first).
if(SKBUILD)
  install(FILES ${FJ_DBC} DESTINATION flexjoint/data)
endif()

# The interpreter: scikit-build's, else the first python3 on PATH (pyenv/venv before /usr/bin).
if(NOT FJ_PYTHON)
  if(SKBUILD AND Python3_EXECUTABLE)
    set(FJ_PYTHON_DEFAULT ${Python3_EXECUTABLE})
  else()
    find_program(FJ_PYTHON_DEFAULT NAMES python3 python)
  endif()
  set(FJ_PYTHON ${FJ_PYTHON_DEFAULT} CACHE FILEPATH "Python 3 with cantools, for code generation")
endif()
execute_process(COMMAND ${FJ_PYTHON} -c "import cantools; print(cantools.__version__)"
                RESULT_VARIABLE FJ_CANTOOLS_RC OUTPUT_VARIABLE FJ_CANTOOLS_VERSION
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT FJ_CANTOOLS_RC EQUAL 0)
  if(SKBUILD)
    # The Python wheel does not need the C codec (the package uses cantools directly).
    message(STATUS "fj_protocol: skipped, no cantools in ${FJ_PYTHON}")
    return()
  endif()
  message(FATAL_ERROR "fj_protocol needs cantools in ${FJ_PYTHON} to generate the codec from "
                      "the DBC: pip install cantools, or pass -DFJ_PYTHON=/path/to/python3")
endif()
message(STATUS "fj_protocol: cantools ${FJ_CANTOOLS_VERSION} (${FJ_PYTHON})")

add_custom_command(
  OUTPUT ${FJ_PROTO_GEN_DIR}/fj_dbc.c ${FJ_PROTO_GEN_DIR}/fj_dbc.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FJ_PROTO_GEN_DIR}
  COMMAND ${FJ_PYTHON} -m cantools generate_c_source --no-floating-point-numbers --use-float
          --database-name fj_dbc --output-directory ${FJ_PROTO_GEN_DIR} ${FJ_DBC}
  DEPENDS ${FJ_DBC}
  COMMENT "Generating the CAN codec from protocol/flexjoint.dbc"
  VERBATIM)

add_library(fj_protocol STATIC
  fj_e2e.c
  fj_unwrap.c
  fj_proto.c
  ${FJ_PROTO_GEN_DIR}/fj_dbc.c)
target_include_directories(fj_protocol
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${FJ_PROTO_GEN_DIR})
target_compile_options(fj_protocol PRIVATE ${FJ_WARNINGS})
set_target_properties(fj_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)

