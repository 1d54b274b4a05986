cmake_minimum_required(VERSION 3.20)
project(flexjoint VERSION 0.1.0 LANGUAGES C)

# The firmware core is C99 with no allocation and no I/O; see firmware/README.md.
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
include(GNUInstallDirs)

option(FJ_BUILD_TESTS "Build the C unit tests (ctest)" ON)
option(FJ_BUILD_PYTHON_LIB "Build the shared library that the Python package loads" ON)

# Warning set of all C code (STYLE.md): every warning is an error.
set(FJ_WARNINGS
  -Wall -Wextra -Werror -pedantic -Wconversion -Wsign-conversion -Wdouble-promotion
  -Wswitch-enum -Wfloat-equal -Wcast-align -Wshadow -Wstrict-prototypes -Wmissing-prototypes)

include(cmake/fj_settings.cmake)
add_subdirectory(firmware)
add_subdirectory(firmware/protocol)
add_subdirectory(firmware/drive)
if(TARGET fj_drive)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    add_subdirectory(firmware/ports/linux)
  endif()
endif()
if(FJ_BUILD_PYTHON_LIB AND NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(firmware/ports/python)
endif()
if(NOT CMAKE_CROSSCOMPILING AND FJ_PYTHON)
  add_subdirectory(protocol/lcm)
endif()

# The QEMU Cortex-M4F target (cross builds) and its benchmark, which host builds compile too.
add_subdirectory(firmware/ports/qemu-mps2)
add_subdirectory(firmware/ports/stm32g4)

# `cmake --install`: the libraries, headers, fj-drive and the package files that let another
# firmware find_package(flexjoint) (or use pkg-config) and link the core (cmake/fj_install.cmake).
if(NOT SKBUILD)
  include(cmake/fj_install.cmake)
endif()

# On a cross build the tests run under QEMU (tests/c/cross.cmake).
if(FJ_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/c)
endif()
