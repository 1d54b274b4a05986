# Cross builds (preset cortex-m4f): every C test below is built for Cortex-M4F and run under QEMU
# (firmware/ports/qemu-mps2, machine mps2-an386, semihosting). Included by tests/c/CMakeLists.txt
# before any test is defined: from here on, executables link the port's start-up and semihosting,
# and add_test(COMMAND target) runs the target through QEMU (CMAKE_CROSSCOMPILING_EMULATOR), whose
# exit code is the test's. Tests whose command is not a target (a Python check) still run on the host.
if(NOT TARGET fj_port_qemu_mps2)
  message(FATAL_ERROR "C tests in a cross build need the QEMU port (firmware/ports/qemu-mps2, Arm "
                      "only); configure with -DFJ_BUILD_TESTS=OFF to build without tests")
endif()
get_target_property(FJ_QEMU_MPS2_COMMAND fj_port_qemu_mps2 FJ_RUN_COMMAND)
if(NOT FJ_QEMU_SYSTEM_ARM)
  message(FATAL_ERROR "C tests in a cross build run under qemu-system-arm, which is not installed "
                      "(Debian: apt-get install qemu-system-arm); or configure with -DFJ_BUILD_TESTS=OFF")
endif()
set(CMAKE_CROSSCOMPILING_EMULATOR ${FJ_QEMU_MPS2_COMMAND})
link_libraries(fj_port_qemu_mps2)

# The benchmark (firmware/ports/qemu-mps2/bench.c) with the lab configuration: every step FJ_OK.
add_test(NAME qemu_bench COMMAND ${FJ_QEMU_MPS2_COMMAND} $<TARGET_FILE:fj_bench>)
