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
endif()
if(SKBUILD)
  install(TARGETS flexjoint_core LIBRARY DESTINATION flexjoint/_native)
  install(FILES ${PROJECT_SOURCE_DIR}/protocol/lcm/flexjoint.lcm DESTINATION flexjoint/data)
endif()
