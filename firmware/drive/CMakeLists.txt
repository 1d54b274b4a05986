# The drive: state machine, watchdog and parameter service around the loop (fj_core), speaking the
# CAN protocol (fj_protocol). Pure C99 like the core; every port links it.
add_library(fj_drive STATIC fj_drive.c)
target_include_directories(fj_drive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fj_drive PUBLIC fj_core fj_protocol)
target_compile_options(fj_drive PRIVATE ${FJ_WARNINGS})
