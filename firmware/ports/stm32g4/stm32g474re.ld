/*
 * STM32G474RE: 512 KiB flash at 0x08000000, 128 KiB SRAM at 0x20000000 (SRAM1 80 KiB, SRAM2
 * 16 KiB and CCM SRAM 32 KiB, contiguous at this alias; RM0440 "Memory and bus architecture").
 *
 * RAM from the bottom: .data and .tdata (copied from flash by the reset handler, fj_g4_startup.c),
 * then .tbss and .bss (zeroed); at the top the stack (8 KiB, growing down) with a 256-byte guard
 * below it, which the MPU makes inaccessible (fj_g4_startup.c): an overflow faults before it
 * reaches .bss, and the fault handlers need no stack. TLS is picolibc's errno.
 */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 512K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

ENTRY(fj_g4_isr_reset)

fj_ld_stack_size = 8K;
fj_ld_stack_guard_size = 256; /* FJ_G4_STACK_GUARD_LOG2 in fj_g4_startup.c: an MPU region, aligned to its size */

SECTIONS
{
  .vectors : {
    KEEP(*(.vectors))
  } > FLASH

  .text : {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  .data : ALIGN(4) {
    fj_ld_data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
  } > RAM AT > FLASH
  fj_ld_data_load = LOADADDR(.data);

  /* Thread-local data right after .data: one copy loop initialises both. */
  .tdata : ALIGN(4) {
    fj_ld_tls_base = .;
    *(.tdata .tdata.*)
    . = ALIGN(4);
    fj_ld_data_end = .;
  } > RAM AT > FLASH

  .tbss (NOLOAD) : ALIGN(4) {
    fj_ld_bss_start = .;
    *(.tbss .tbss.*)
    . = ALIGN(4);
  } > RAM
  /* The linker does not advance the location counter over a TLS .tbss: reserve its bytes. */
  .tbss_space (NOLOAD) : {
    . = ADDR(.tbss) + SIZEOF(.tbss);
  } > RAM

  .bss (NOLOAD) : ALIGN(4) {
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    fj_ld_bss_end = .;
  } > RAM

  /* The guard and the stack at the very top of SRAM. */
  .stack ORIGIN(RAM) + LENGTH(RAM) - fj_ld_stack_size - fj_ld_stack_guard_size (NOLOAD) : {
    fj_ld_stack_guard = .;
    . = . + fj_ld_stack_guard_size;
    . = . + fj_ld_stack_size;
    fj_ld_stack_top = .;
  } > RAM

  /* picolibc's _set_tls() and TLS accesses (ARM EABI: the thread pointer is 8 bytes before the
   * TLS block, or the block's alignment if larger). */
  __tls_align = MAX(ALIGNOF(.tdata), ALIGNOF(.tbss));
  __arm32_tls_tcb_offset = MAX(8, __tls_align);
  __tls_size = SIZEOF(.tdata) + SIZEOF(.tbss);

  /DISCARD/ : {
    *(.note .note.*)
    *(.comment)
    *(.eh_frame .eh_frame.*)
    *(.ARM.extab* .gnu.linkonce.armextab.*)
  }
}

ASSERT(ADDR(.vectors) == ORIGIN(FLASH), "the vector table must start the flash image")
ASSERT(SIZEOF(.vectors) == 4 * (16 + 102), "vector table: 16 core entries and 102 IRQs")
ASSERT(fj_ld_bss_end <= fj_ld_stack_guard, "RAM: .data and .bss run into the stack guard")
ASSERT(fj_ld_stack_guard % fj_ld_stack_guard_size == 0, "the stack guard must be aligned to its size (MPU)")
ASSERT(fj_ld_stack_top == ORIGIN(RAM) + LENGTH(RAM), "the stack must end at the top of SRAM")
ASSERT(fj_ld_data_end - fj_ld_data_start == SIZEOF(.data) + SIZEOF(.tdata), ".data and .tdata must be contiguous")
ASSERT(LOADADDR(.tdata) == LOADADDR(.data) + SIZEOF(.data), "the flash images of .data and .tdata must be contiguous")
