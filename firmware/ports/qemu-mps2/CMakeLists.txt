# firmware/ports/qemu-mps2: Cortex-M4F under QEMU (machine mps2-an386), with picolibc's semihosting
# start-up (crt0-semihost: vector table, FPU enable, .data/.bss set-up, argv, exit code), so this
# port needs no start-up code of its own. stdout and the exit code reach the host through
# semihosting; QEMU exits with the program's exit code.
#
# Cross builds (preset cortex-m4f): the interface library fj_port_qemu_mps2 carries the link
# options and, as property FJ_RUN_COMMAND, the QEMU command line that runs an image (the C unit
# tests use it through tests/c/cross.cmake); fj_bench.elf (bench.c, run by ctest too); and the two
# size images of `flexjoint bench`. Host builds with tests: bench.c is portable C99, and the host
# fj_bench is the same program, for `flexjoint bench`'s ARM-vs-host comparison and host timings.

# fj_bench: bench.c with the C library's expf, sinf, cosf, tanhf. fj_bench_portable: the same with
# bench_libm.c's, on both machines (link-time --wrap of every elementary function the core calls),
# so that the host and Cortex-M4F must agree bit for bit (bench_libm.c says why). Both carry the
# authentication benchmark (bench.c's mac=N: fj_protocol's SipHash-2-4 and fj_secoc, against
# bench_aes_cmac.c's AES-128-CMAC, kept here only as the comparison of docs/authentication.md).
function(fj_add_bench)
  set(lab ${CMAKE_CURRENT_BINARY_DIR}/fj_bench_lab_settings.c) # the lab scenario's settings
  fj_scenario_settings(OUT ${lab} SYMBOL fj_lab_settings SCENARIO lab)
  add_executable(fj_bench bench.c bench_aes_cmac.c ${lab})
  add_executable(fj_bench_portable bench.c bench_aes_cmac.c bench_libm.c ${lab})
  target_compile_definitions(fj_bench_portable PRIVATE FJ_BENCH_PORTABLE_LIBM=1)
  target_link_options(fj_bench_portable PRIVATE
    "LINKER:--wrap=expf,--wrap=sinf,--wrap=cosf,--wrap=sincosf,--wrap=tanhf")
  foreach(t fj_bench fj_bench_portable)
    target_link_libraries(${t} PRIVATE fj_core fj_drive_config fj_protocol fj_drive ${ARGN})
    target_compile_options(${t} PRIVATE ${FJ_WARNINGS})
  endforeach()
endfunction()

if(NOT CMAKE_CROSSCOMPILING)
  if(FJ_BUILD_TESTS)
    fj_add_bench()
  endif()
  return()
endif()

if(NOT CMAKE_SYSTEM_PROCESSOR STREQUAL "arm")
  message(STATUS "qemu-mps2 port: skipped (not an Arm cross build)")
  return()
endif()

# mps2-an386: 4 MiB of code SRAM at 0x0, 4 MiB of data SRAM at 0x20000000 (QEMU's model); a
# 64 KiB stack (picolibc.ld reserves 2 KiB by default).
add_library(fj_port_qemu_mps2 INTERFACE)
target_link_options(fj_port_qemu_mps2 INTERFACE
  --oslib=semihost --crt0=semihost
  "LINKER:--defsym=__flash=0x0" "LINKER:--defsym=__flash_size=0x400000"
  "LINKER:--defsym=__ram=0x20000000" "LINKER:--defsym=__ram_size=0x400000"
  "LINKER:--defsym=__stack_size=0x10000")

find_program(FJ_QEMU_SYSTEM_ARM qemu-system-arm)
set(FJ_QEMU_MPS2_COMMAND
  ${FJ_QEMU_SYSTEM_ARM} -M mps2-an386 -nographic
  -semihosting-config enable=on,target=native -kernel)
set_target_properties(fj_port_qemu_mps2 PROPERTIES FJ_RUN_COMMAND "${FJ_QEMU_MPS2_COMMAND}")

fj_add_bench(fj_port_qemu_mps2)

# Size images (not run): the core as a drive links it, and the same image without the core.
foreach(image size_core size_empty)
  add_executable(fj_${image} ${image}.c)
  target_link_libraries(fj_${image} PRIVATE fj_core fj_port_qemu_mps2)
  target_compile_options(fj_${image} PRIVATE ${FJ_WARNINGS})
endforeach()
