# C unit tests. Each test is a small executable using the one harness, tests/c/fj_test.h.
if(CMAKE_CROSSCOMPILING)
  include(cross.cmake) # cortex-m4f: the same tests, run under QEMU
endif()

# The lab scenario's settings (fj_lab_config.h), for test_loop and the drive's tests.
fj_add_lab_config()

add_subdirectory(core) # firmware/core: test_status, test_filter2, ..., test_loop, test_signals
add_subdirectory(protocol)
add_subdirectory(ports) # firmware/ports/stm32g4: the protections' pure functions
if(TARGET fj_drive)
  add_subdirectory(drive)
endif()
if(TARGET fj_lcm_types)
  add_subdirectory(lcm)
endif()
