# The drive's configuration (its own settings and the parameter service's one table around the
# core's): needs only fj_core, so hosts and benchmarks that configure a drive link it alone.
add_library(fj_drive_config STATIC fj_drive_config.c)
target_include_directories(fj_drive_config PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexjoint>)
target_link_libraries(fj_drive_config PUBLIC fj_core)
target_compile_options(fj_drive_config PRIVATE ${FJ_WARNINGS})

# The drive: state machine, watchdog and parameter service around the loop (fj_core), speaking the
# CAN protocol (fj_protocol). Pure C99 like the core; every port links it.
if(TARGET fj_protocol)
  add_library(fj_drive STATIC fj_drive.c)
  target_include_directories(fj_drive PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexjoint>)
  target_link_libraries(fj_drive PUBLIC fj_drive_config fj_protocol)
  target_compile_options(fj_drive PRIVATE ${FJ_WARNINGS})
endif()
