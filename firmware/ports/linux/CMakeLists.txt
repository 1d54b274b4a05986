# fj-drive: the drive on Linux SocketCAN (HIL/SIL executable), see fj_drive_main.c.
add_executable(fj-drive fj_drive_main.c)
target_link_libraries(fj-drive PRIVATE fj_drive)
target_compile_options(fj-drive PRIVATE -Wall -Wextra -Werror -Wshadow -Wdouble-promotion)

# In the Python package's wheel (scikit-build-core): fj-drive inside the package, where
# flexjoint.runs.hil.drive_binary finds it (flexjoint.resources.package_program), and in the
# environment's scripts folder, so that `fj-drive --can vcan0` runs from an activated venv.
if(SKBUILD)
  install(TARGETS fj-drive RUNTIME DESTINATION flexjoint/bin)
  install(TARGETS fj-drive RUNTIME DESTINATION ${SKBUILD_SCRIPTS_DIR})
endif()
