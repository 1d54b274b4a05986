# fj_scenario_settings(OUT <file.c> SYMBOL <name> SCENARIO <name or .toml, empty: none> [SET NAME=VALUE ...])
#
# The one path from a scenario's TOML to C: a custom command runs tools/lab_settings.py (Python's
# standard library only; it imports nothing of the flexjoint package) at build time, writing an
# fj_drive_setting_t array <name>[] and <name>_count (fj_drive_config.h) that fj_drive_config_apply()
# applies. The scenario, its overlays, the parameter tables and the plant presets are dependencies.
if(NOT FJ_SETTINGS_PYTHON)
  if(FJ_PYTHON)
    set(FJ_SETTINGS_PYTHON ${FJ_PYTHON})
  else()
    find_package(Python3 3.11 COMPONENTS Interpreter QUIET)
    set(FJ_SETTINGS_PYTHON ${Python3_EXECUTABLE})
  endif()
endif()

function(fj_scenario_settings)
  cmake_parse_arguments(A "" "OUT;SYMBOL;SCENARIO" "SET" ${ARGN})
  if(NOT FJ_SETTINGS_PYTHON)
    message(FATAL_ERROR "fj_scenario_settings: no Python >= 3.11 (set FJ_PYTHON)")
  endif()
  set(src ${PROJECT_SOURCE_DIR})
  set(scenarios ${src}/emulator/flexjoint/scenarios)
  set(depends ${src}/tools/lab_settings.py ${src}/firmware/core/fj_params.c ${src}/firmware/drive/fj_drive_config.c)
  if(A_SCENARIO)
    foreach(candidate ${A_SCENARIO} ${scenarios}/${A_SCENARIO}.toml)
      if(EXISTS ${candidate} AND NOT IS_DIRECTORY ${candidate})
        list(APPEND depends ${candidate})
      endif()
    endforeach()
    # A scenario may apply built-in overlays (scenario.overlays, e.g. lab's tuned gains), and its
    # nominal.* default to the plant preset's: a change there must regenerate the settings too.
    file(GLOB overlays CONFIGURE_DEPENDS ${scenarios}/overlays/*.toml)
    file(GLOB_RECURSE package_sources CONFIGURE_DEPENDS ${src}/emulator/flexjoint/*.py)
    list(APPEND depends ${overlays} ${package_sources})
  endif()
  set(args)
  foreach(setting IN LISTS A_SET)
    list(APPEND args --set ${setting})
  endforeach()
  add_custom_command(
    OUTPUT ${A_OUT}
    COMMAND ${FJ_SETTINGS_PYTHON} ${src}/tools/lab_settings.py "${A_SCENARIO}" --out ${A_OUT} --symbol ${A_SYMBOL} ${args}
    DEPENDS ${depends}
    COMMENT "Drive settings ${A_SYMBOL}[] of scenario '${A_SCENARIO}'"
    VERBATIM)
endfunction()

# fj_lab_config: the lab scenario's settings for C tests and fuzz targets (tests/c/fj_lab_config.h).
function(fj_add_lab_config)
  if(TARGET fj_lab_config)
    return()
  endif()
  set(out ${PROJECT_BINARY_DIR}/generated/fj_lab_settings.c)
  fj_scenario_settings(OUT ${out} SYMBOL fj_lab_settings SCENARIO lab)
  add_library(fj_lab_config STATIC ${PROJECT_SOURCE_DIR}/tests/c/fj_lab_config.c ${out})
  target_include_directories(fj_lab_config PUBLIC ${PROJECT_SOURCE_DIR}/tests/c)
  target_link_libraries(fj_lab_config PUBLIC fj_drive_config)
  target_compile_options(fj_lab_config PRIVATE ${FJ_WARNINGS})
endfunction()
