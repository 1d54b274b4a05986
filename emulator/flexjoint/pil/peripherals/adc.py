"""ADC1 and the ADC1/ADC2 common registers (RM0440 chapter "Analog-to-digital converters (ADC)":
"ADC on-off control", "Calibration", "Single conversion mode"), as the drive mode reads its
current-sense input.

Modelled: CR reset in deep power-down (DEEPPWD); ADCAL (single-ended calibration) completes at once
and clears; ADEN sets ISR.ADRDY; ADSTART converts the first channel of the regular sequence (SQR1.SQ1)
at once: DR gets that input's code (``inputs``, set by the run from the plant's current sensor),
ISR.EOC and EOS are set and ADSTART clears; reading DR clears EOC; ISR flags are write-1-to-clear.
SMPR1/2, CFGR, the common CCR are storage. Not modelled: conversion and calibration times, sequences
longer than one, injected channels, the analog watchdogs, ADC2.
"""

from __future__ import annotations

from flexjoint.pil.peripherals.base import Clock, Peripheral

ISR, IER, CR, CFGR, CFGR2, SMPR1, SMPR2, SQR1, DR = 0x00, 0x04, 0x08, 0x0C, 0x10, 0x14, 0x18, 0x30, 0x40
CCR = 0x308  # ADC12_CCR (common registers at 0x50000300)
ADRDY, EOC, EOS = 1 << 0, 1 << 2, 1 << 3
ADEN, ADSTART, ADVREGEN, DEEPPWD, ADCAL = 1 << 0, 1 << 2, 1 << 28, 1 << 29, 1 << 31


class Adc12(Peripheral):
    name = "ADC1"
    REGISTERS = {
        ISR: ("ISR", 0),
        IER: ("IER", 0),
        CR: ("CR", DEEPPWD),
        CFGR: ("CFGR", 0x8000_0000),
        CFGR2: ("CFGR2", 0),
        SMPR1: ("SMPR1", 0),
        SMPR2: ("SMPR2", 0),
        SQR1: ("SQR1", 0),
        DR: ("DR", 0),
        0x300: ("ADC12_CSR", 0),
        CCR: ("ADC12_CCR", 0),
    }

    def __init__(self, base: int, clock: Clock) -> None:
        super().__init__(base, clock)
        self.inputs: dict[int, int] = {}  # channel -> the 12-bit code it converts to
        self.conversions = 0

    def on_read(self, offset: int, value: int) -> int:
        if offset == DR:
            self.regs[ISR] &= ~EOC
        return value

    def on_write(self, offset: int, old: int, value: int) -> int:
        if offset == ISR:
            return old & ~value
        if offset == CR:
            value &= ~ADCAL  # calibration done at once
            if value & ADEN:
                self.regs[ISR] |= ADRDY if not old & ADEN else 0
            if value & ADSTART and value & ADEN:
                channel = self.regs[SQR1] >> 6 & 0x1F
                self.regs[DR] = self.inputs.get(channel, 0) & 0xFFF
                self.regs[ISR] |= EOC | EOS
                self.conversions += 1
                value &= ~ADSTART
            return value
        if offset == DR:
            return old
        return value
