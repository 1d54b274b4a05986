set(FJ_CORE_SOURCES
  core/fj_status.c
  core/fj_filter2.c
  core/fj_fuzzy.c
  core/fj_controller.c
  core/fj_pid.c
  core/fj_velocity.c
  core/fj_matrix.c
  core/fj_observer.c
  core/fj_trig.c
  core/fj_reference.c
  core/fj_params.c
  core/fj_loop.c
  core/fj_signals.c)

# Compiled once, linked both as the firmware's static library and into the shared library
# that the Python bench loads (firmware/ports/python).
add_library(fj_core_objects OBJECT ${FJ_CORE_SOURCES})
target_include_directories(fj_core_objects PUBLIC core)
target_compile_options(fj_core_objects PRIVATE ${FJ_WARNINGS})
find_library(FJ_LIBM m)

add_library(fj_core STATIC $<TARGET_OBJECTS:fj_core_objects>)
target_include_directories(fj_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/core>
                                          $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexjoint>)
if(FJ_LIBM)
  target_link_libraries(fj_core PUBLIC $<BUILD_INTERFACE:${FJ_LIBM}> $<INSTALL_INTERFACE:m>)
endif()
