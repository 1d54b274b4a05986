"""One small model per STM32G474 (and Cortex-M4 system) block the image touches, each a register file
with the behaviour RM0440 gives it (``base.Peripheral``)."""
