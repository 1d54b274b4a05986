add_executable(test_lcm_types test_lcm_types.c)
target_link_libraries(test_lcm_types PRIVATE fj_lcm_types)
target_include_directories(test_lcm_types PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_test(NAME test_lcm_types COMMAND test_lcm_types)
