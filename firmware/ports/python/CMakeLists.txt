# libflexjoint_core.so: the core, the drive's configuration (its one parameter table), and (where the
# protocol is built) the drive with its CAN codec,
# for the Python bench (emulator/flexjoint/core.py loads it with ctypes).
set_target_properties(fj_core_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_library(flexjoint_core SHARED $<TARGET_OBJECTS:fj_core_objects>)
if(FJ_LIBM)
  target_link_libraries(flexjoint_core PRIVATE ${FJ_LIBM})
endif()
set_target_properties(fj_drive_config PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_sources(flexjoint_core PRIVATE $<TARGET_OBJECTS:fj_drive_config>)
if(TARGET fj_drive)
  set_target_properties(fj_drive fj_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_sources(flexjoint_core PRIVATE $<TARGET_OBJECTS:fj_drive> $<TARGET_OBJECTS:fj_protocol>)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    # The emulator's lockstep periods over a SocketCAN socket (fj_lockstep.h), on the protocol's codec.
    target_sources(flexjoint_core PRIVATE fj_lockstep.c)
    target_include_directories(flexjoint_core PRIVATE ${PROJECT_SOURCE_DIR}/firmware/protocol)
  endif()
endif()
# The emulated arm and the batched loop of `flexjoint sim` (fj_plant.h): the emulator's, not the
# firmware's. No fused multiply-add, so its arithmetic is the Python integrator's, operation for operation.
target_sources(flexjoint_core PRIVATE fj_plant.c)
target_include_directories(flexjoint_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/firmware/core)
target_compile_options(flexjoint_core PRIVATE ${FJ_WARNINGS} -ffp-contract=off)
if(SKBUILD)
  install(TARGETS flexjoint_core LIBRARY DESTINATION flexjoint/_native)
  install(FILES ${PROJECT_SOURCE_DIR}/protocol/lcm/flexjoint.lcm DESTINATION flexjoint/data)
endif()
