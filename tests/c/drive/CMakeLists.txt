# The drive's state machine, watchdog and parameter service, driven through CAN frames only.
add_executable(test_drive test_drive.c)
target_link_libraries(test_drive PRIVATE fj_drive)
target_include_directories(test_drive PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_options(test_drive PRIVATE ${FJ_WARNINGS})
add_test(NAME test_drive COMMAND test_drive)
