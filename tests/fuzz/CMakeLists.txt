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

set(FJ_FUZZ_TARGETS fuzz_proto_decode fuzz_drive fuzz_params fuzz_linux_port fuzz_linux_args fuzz_g4_can)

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
# fj-drive's port logic without its system calls (firmware/ports/linux/fj_linux.c), built with the
# targets' warning set and sanitizers.
set(FJ_FUZZ_LINUX_PORT ${FJ_FUZZ_DIR}/../../firmware/ports/linux)
foreach(t fuzz_linux_port fuzz_linux_args)
  target_sources(${t} PRIVATE ${FJ_FUZZ_LINUX_PORT}/fj_linux.c)
  target_include_directories(${t} PRIVATE ${FJ_FUZZ_LINUX_PORT})
  target_link_libraries(${t} PRIVATE fj_drive fj_lab_config)
endforeach()
# The STM32G4 port's CAN driver (firmware/ports/stm32g4/fj_g4_can.c) as it is, built for the host:
# tests/fuzz/g4_host/fj_g4_host_regs.h, included before anything else, sends every register access to
# the target's model (the board images are built by the preset stm32g4 and never see it).
set(FJ_FUZZ_G4_PORT ${FJ_FUZZ_DIR}/../../firmware/ports/stm32g4)
target_sources(fuzz_g4_can PRIVATE ${FJ_FUZZ_G4_PORT}/fj_g4_can.c)
target_compile_options(fuzz_g4_can PRIVATE -include ${FJ_FUZZ_DIR}/g4_host/fj_g4_host_regs.h)
target_include_directories(fuzz_g4_can PRIVATE ${FJ_FUZZ_G4_PORT})
target_link_libraries(fuzz_g4_can PRIVATE fj_protocol)

if(FJ_BUILD_TESTS AND NOT FJ_FUZZ_LIBFUZZER AND NOT CMAKE_CROSSCOMPILING)
  foreach(t ${FJ_FUZZ_TARGETS})
    set(dirs ${FJ_FUZZ_DIR}/corpus/${t})
    if(IS_DIRECTORY ${FJ_FUZZ_DIR}/regressions/${t})
      list(APPEND dirs ${FJ_FUZZ_DIR}/regressions/${t})
    endif()
    add_test(NAME fuzz_replay_${t} COMMAND ${t} ${dirs})
  endforeach()
endif()
