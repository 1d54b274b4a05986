# The decisions of the STM32G4 port's protections (firmware/ports/stm32g4/fj_g4_safety.c): pure
# functions, built here for the host (or the cross build's QEMU) without any register code.
set(FJ_G4_PORT_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../../firmware/ports/stm32g4)
add_executable(test_g4_safety test_g4_safety.c ${FJ_G4_PORT_DIR}/fj_g4_safety.c)
target_include_directories(test_g4_safety PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/.. ${FJ_G4_PORT_DIR})
target_compile_options(test_g4_safety PRIVATE ${FJ_WARNINGS})
if(FJ_LIBM)
  target_link_libraries(test_g4_safety PRIVATE ${FJ_LIBM})
endif()
add_test(NAME test_g4_safety COMMAND test_g4_safety)
