# The drive's state machine, watchdog and parameter service, driven through CAN frames only.
add_executable(test_drive test_drive.c)
target_link_libraries(test_drive PRIVATE fj_drive fj_lab_config)
target_include_directories(test_drive PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_options(test_drive PRIVATE ${FJ_WARNINGS})
add_test(NAME test_drive COMMAND test_drive)

# The drive's configuration and the one parameter table by wire index (needs only the core).
add_executable(test_drive_config test_drive_config.c)
target_link_libraries(test_drive_config PRIVATE fj_drive_config)
target_include_directories(test_drive_config PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_options(test_drive_config PRIVATE ${FJ_WARNINGS})
add_test(NAME test_drive_config COMMAND test_drive_config)

# The drive with a key: the resync, secured frames, refused foreign frames, the AUTH fault.
add_executable(test_drive_secoc test_drive_secoc.c)
target_link_libraries(test_drive_secoc PRIVATE fj_drive fj_lab_config)
target_include_directories(test_drive_secoc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_options(test_drive_secoc PRIVATE ${FJ_WARNINGS})
add_test(NAME test_drive_secoc COMMAND test_drive_secoc)
