# Cross toolchain: Cortex-M4F (ARMv7E-M, single-precision FPU, hard-float ABI) with the GNU Arm
# Embedded compiler and picolibc (Debian: gcc-arm-none-eabi, picolibc-arm-none-eabi).
#
#   cmake --preset cortex-m4f     (CMakePresets.json), or
#   cmake -B build/x -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi-cortex-m4f.cmake
#
# Only the CPU, the ABI and the C library are chosen here. How an image starts and talks to the
# world (semihosting under QEMU, a vector table on a real part) belongs to its port under
# firmware/ports/. Warnings are the project's FJ_WARNINGS (CMakeLists.txt), errors as on the host.
# No fast-math: with -std=c99 GCC defaults to -ffp-contract=off, so no multiply-add is fused here
# or on the host, and the step's float32 results can agree bit for bit (`flexjoint bench` checks).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(FJ_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_AR arm-none-eabi-ar CACHE FILEPATH "")
set(CMAKE_RANLIB arm-none-eabi-ranlib CACHE FILEPATH "")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "")
set(CMAKE_OBJCOPY arm-none-eabi-objcopy CACHE FILEPATH "")

set(CMAKE_EXECUTABLE_SUFFIX_C .elf)

# A bare-metal compiler cannot link a test program without a port's start-up code.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# picolibc's speed-optimised build (--picolibc-buildtype=release): its memcpy moves words, the default
# size-optimised one moves bytes, which costs the controller step about 560 instructions (its
# struct copies) for about 1.7 KiB less flash. -fsingle-precision-constant is not used: the core
# writes every constant with an F suffix (-Wdouble-promotion catches the rest), and the host must
# compile the same program for `flexjoint bench`'s bit-for-bit comparison.
# FJ_PARAMS_NO_TEXT: the parameter table's units and one-line docs stay on hosts (fj_params.c); in a
# drive's flash they were the largest part of the parameter table (`flexjoint bench` lists each object).
set(CMAKE_C_FLAGS_INIT "${FJ_CPU_FLAGS} --specs=picolibc.specs --picolibc-buildtype=release -ffunction-sections -fdata-sections -DFJ_PARAMS_NO_TEXT")
set(CMAKE_ASM_FLAGS_INIT "${FJ_CPU_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,--gc-sections")

# Libraries and headers come from the compiler's own multilib (picolibc's libc.a holds libm), never
# from the host: find_library(m) must not pick /usr/lib/x86_64-linux-gnu/libm.so.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
