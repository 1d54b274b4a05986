# C unit tests of the firmware core. Each test is a small executable using fj_test.h.
if(CMAKE_CROSSCOMPILING)
  include(cross.cmake) # cortex-m4f: the same tests, run under QEMU
endif()

function(fj_add_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE fj_core)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${FJ_WARNINGS})
  add_test(NAME ${name} COMMAND ${name})
endfunction()

# Black-box tests of firmware/core (tools/coverage.sh measures their branch coverage).
fj_add_test(test_status)
fj_add_test(test_filter2)
fj_add_test(test_fuzzy)
fj_add_test(test_velocity)
fj_add_test(test_observer)
fj_add_test(test_reference)
fj_add_test(test_params)
fj_add_test(test_controller)
fj_add_test(test_controller_robust)
fj_add_test(test_loop)
fj_add_test(test_signals)

add_subdirectory(protocol)
if(TARGET fj_drive)
  add_subdirectory(drive)
endif()
if(TARGET fj_lcm_types)
  add_subdirectory(lcm)
endif()
