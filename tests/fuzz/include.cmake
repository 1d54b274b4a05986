# Injected into the top-level project by the presets "fuzz" and "asan" through the standard cache
# variable CMAKE_PROJECT_flexjoint_INCLUDE (CMake runs it right after project()), so that the fuzz
# targets join the build without a change to the top-level CMakeLists.txt. tests/fuzz/CMakeLists.txt
# is include()d (CMake allows no add_subdirectory there) at the end of the top-level directory, when
# fj_core, fj_protocol and fj_drive exist; EVAL bakes its path in now (a deferred call would expand
# ${CMAKE_CURRENT_LIST_DIR} only when it runs). A top-level `add_subdirectory(tests/fuzz)` would do too.
cmake_language(EVAL CODE "cmake_language(DEFER CALL include [[${CMAKE_CURRENT_LIST_DIR}/CMakeLists.txt]])")
