# Fuzz targets of the firmware (docs/safety.md). Added to the build by the presets "fuzz" and
# "asan" through tests/fuzz/include.cmake, never by the default build.
#
# FJ_FUZZ_LIBFUZZER=ON (preset "fuzz", clang): each target links libFuzzer (-fsanitize=fuzzer);
# the preset's C flags add -fsanitize=fuzzer-no-link,address,undefined to every library, so the
# firmware is coverage-instrumented and sanitized. tools/fuzz.sh runs them.
# Otherwise (preset "asan", any compiler): each target links replay_main.c and ctest replays the
# committed seed corpus and tests/fuzz/regressions/ once, under the preset's sanitizers.
option(FJ_FUZZ_LIBFUZZER "Link the fuzz targets with libFuzzer (clang only)" OFF)
set(FJ_FUZZ_DIR ${CMAKE_CURRENT_LIST_DIR}) # also right when this file is include()d from elsewhere

set(FJ_FUZZ_TARGETS fuzz_proto_decode fuzz_drive fuzz_params)

foreach(t ${FJ_FUZZ_TARGETS})
  if(FJ_FUZZ_LIBFUZZER)
    add_executable(${t} ${FJ_FUZZ_DIR}/${t}.c)
    target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${t} ${FJ_FUZZ_DIR}/${t}.c ${FJ_FUZZ_DIR}/replay_main.c)
  endif()
  target_include_directories(${t} PRIVATE ${FJ_FUZZ_DIR} ${FJ_FUZZ_DIR}/../c)
  target_compile_options(${t} PRIVATE ${FJ_WARNINGS})
  if(FJ_LIBM)
    target_link_libraries(${t} PRIVATE ${FJ_LIBM})
  endif()
endforeach()
target_link_libraries(fuzz_proto_decode PRIVATE fj_protocol)
fj_add_lab_config()
target_link_libraries(fuzz_drive PRIVATE fj_drive fj_lab_config)
target_link_libraries(fuzz_params PRIVATE fj_drive_config fj_lab_config)

if(FJ_BUILD_TESTS AND NOT FJ_FUZZ_LIBFUZZER AND NOT CMAKE_CROSSCOMPILING)
  foreach(t ${FJ_FUZZ_TARGETS})
    set(dirs ${FJ_FUZZ_DIR}/corpus/${t})
    if(IS_DIRECTORY ${FJ_FUZZ_DIR}/regressions/${t})
      list(APPEND dirs ${FJ_FUZZ_DIR}/regressions/${t})
    endif()
    add_test(NAME fuzz_replay_${t} COMMAND ${t} ${dirs})
  endforeach()
endif()
