# Black-box tests of firmware/core (tools/coverage.sh measures their branch coverage), one small
# executable each, with the harness of tests/c/fj_test.h. On a cross build they run under QEMU
# (tests/c/cross.cmake, included by tests/c/CMakeLists.txt before this directory).
function(fj_add_core_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE fj_core)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_compile_options(${name} PRIVATE ${FJ_WARNINGS})
  add_test(NAME ${name} COMMAND ${name})
endfunction()

fj_add_core_test(test_status)
fj_add_core_test(test_filter2)
fj_add_core_test(test_fuzzy)
fj_add_core_test(test_velocity)
fj_add_core_test(test_observer)
fj_add_core_test(test_trig)
fj_add_core_test(test_reference)
fj_add_core_test(test_params)
fj_add_core_test(test_controller)
fj_add_core_test(test_controller_robust)
fj_add_core_test(test_loop)
target_link_libraries(test_loop PRIVATE fj_lab_config)
fj_add_core_test(test_signals)
