# firmware/ports/stm32g4: the drive on an STM32G474RE (NUCLEO-G474RE), see README.md. Cortex-M4F
# cross builds only (preset stm32g4). Two flashable images, each as .elf, .bin and .hex:
#   fj-drive-stm32g4        HIL mode: sensors and voltage over CAN, as fj-drive (the default)
#   fj-drive-stm32g4-drive  drive mode: the board's encoders, current ADC and PWM
# Cache variables: FJ_STM32G4_SCENARIO / FJ_STM32G4_SET (the drive parameters compiled in,
# fj_g4_config.h), FJ_STM32G4_HSE_HZ (clock source), FJ_STM32G4_VBUS_V (drive mode PWM scaling).
if(NOT CMAKE_CROSSCOMPILING OR NOT CMAKE_SYSTEM_PROCESSOR STREQUAL "arm")
  return()
endif()
if(NOT TARGET fj_drive)
  message(STATUS "stm32g4 port: skipped (no fj_drive: the protocol codec needs cantools)")
  return()
endif()

set(FJ_STM32G4_SCENARIO "" CACHE STRING
    "Drive parameters built into the images: a built-in scenario (lab) or a scenario .toml; empty: fj_config_default()")
set(FJ_STM32G4_SET "" CACHE STRING "Overrides of FJ_STM32G4_SCENARIO, a list of NAME=VALUE")
set(FJ_STM32G4_HSE_HZ 0 CACHE STRING "PLL source: 0 = HSI16, else the HSE crystal in Hz (a multiple of 4 MHz)")
set(FJ_STM32G4_VBUS_V 12.0 CACHE STRING "Drive mode: the power stage's supply voltage, V (duty = u / VBUS)")

# The compiled-in parameters (gen_config.py; with a scenario it imports the flexjoint package).
set(FJ_G4_CONFIG_C ${CMAKE_CURRENT_BINARY_DIR}/fj_g4_config.c)
set(FJ_G4_CONFIG_ARGS)
set(FJ_G4_CONFIG_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gen_config.py ${PROJECT_SOURCE_DIR}/firmware/core/fj_params.c)
if(FJ_STM32G4_SCENARIO)
  list(APPEND FJ_G4_CONFIG_ARGS --scenario ${FJ_STM32G4_SCENARIO})
  foreach(candidate ${FJ_STM32G4_SCENARIO} ${PROJECT_SOURCE_DIR}/emulator/flexjoint/scenarios/${FJ_STM32G4_SCENARIO}.toml)
    if(EXISTS ${candidate} AND NOT IS_DIRECTORY ${candidate})
      list(APPEND FJ_G4_CONFIG_DEPENDS ${candidate})
    endif()
  endforeach()
  # A scenario may apply built-in overlays (scenario.overlays, e.g. lab's tuned gains): a new overlay
  # must regenerate the parameters too.
  file(GLOB FJ_G4_OVERLAYS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/emulator/flexjoint/scenarios/overlays/*.toml)
  list(APPEND FJ_G4_CONFIG_DEPENDS ${FJ_G4_OVERLAYS})
endif()
foreach(setting IN LISTS FJ_STM32G4_SET)
  list(APPEND FJ_G4_CONFIG_ARGS --set ${setting})
endforeach()
add_custom_command(
  OUTPUT ${FJ_G4_CONFIG_C}
  COMMAND ${FJ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gen_config.py --out ${FJ_G4_CONFIG_C} ${FJ_G4_CONFIG_ARGS}
  DEPENDS ${FJ_G4_CONFIG_DEPENDS}
  COMMENT "Drive parameters for the STM32G4 images (${FJ_STM32G4_SCENARIO})"
  VERBATIM)

# Start-up, clock, CAN and board hooks: shared by both images.
add_library(fj_stm32g4_hal OBJECT fj_g4_startup.c fj_g4_board.c fj_g4_can.c ${FJ_G4_CONFIG_C})
target_include_directories(fj_stm32g4_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fj_stm32g4_hal PUBLIC fj_protocol)
set(FJ_G4_VBUS ${FJ_STM32G4_VBUS_V})
if(NOT FJ_G4_VBUS MATCHES "[.eE]")
  string(APPEND FJ_G4_VBUS ".0") # a float literal: 24 -> 24.0F
endif()
target_compile_definitions(fj_stm32g4_hal PUBLIC
  FJ_STM32G4_HSE_HZ=${FJ_STM32G4_HSE_HZ} FJ_STM32G4_VBUS_V=${FJ_G4_VBUS}F)
target_compile_options(fj_stm32g4_hal PRIVATE ${FJ_WARNINGS})

set(FJ_G4_LD ${CMAKE_CURRENT_SOURCE_DIR}/stm32g474re.ld)
foreach(image fj-drive-stm32g4 fj-drive-stm32g4-drive)
  add_executable(${image} fj_drive_stm32g4.c)
  target_link_libraries(${image} PRIVATE fj_stm32g4_hal fj_drive) # an OBJECT library: its objects join
  target_compile_options(${image} PRIVATE ${FJ_WARNINGS})
  target_compile_definitions(${image} PRIVATE
    FJ_STM32G4_DRIVE_MODE=$<IF:$<STREQUAL:${image},fj-drive-stm32g4-drive>,1,0>)
  # Our own start-up and linker script instead of picolibc's crt0 and picolibc.ld.
  target_link_options(${image} PRIVATE -nostartfiles -T${FJ_G4_LD}
    "LINKER:-Map=$<TARGET_FILE_DIR:${image}>/${image}.map")
  set_target_properties(${image} PROPERTIES LINK_DEPENDS ${FJ_G4_LD})
  add_custom_command(TARGET ${image} POST_BUILD
    COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:${image}> $<TARGET_FILE_DIR:${image}>/${image}.bin
    COMMAND ${CMAKE_OBJCOPY} -O ihex $<TARGET_FILE:${image}> $<TARGET_FILE_DIR:${image}>/${image}.hex
    COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${image}>
    BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/${image}.bin ${CMAKE_CURRENT_BINARY_DIR}/${image}.hex
    COMMENT "${image}: .bin and .hex, size"
    VERBATIM)
endforeach()
