"""Processor in the loop (``flexjoint pil``): the flashable STM32G474 image run instruction by instruction
in Unicorn's Cortex-M4 model, with models of the peripherals it touches, closed loop with the plant
emulator over the emulated FDCAN (docs/pil.md)."""
