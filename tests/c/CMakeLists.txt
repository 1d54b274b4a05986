# C unit tests of the firmware core. Each test is a small executable using fj_test.h.
function(fj_add_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE fj_core)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${FJ_WARNINGS})
  add_test(NAME ${name} COMMAND ${name})
endfunction()

add_subdirectory(protocol)
