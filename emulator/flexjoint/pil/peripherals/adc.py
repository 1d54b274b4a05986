"""ADC1 and the ADC1/ADC2 common registers (RM0440 chapter "Analog-to-digital converters (ADC)":
"ADC on-off control", "Calibration", "Conversion on external trigger and trigger polarity",
"Injected channel management"), as the drive mode reads its current sense and bus voltage.

Modelled: CR reset in deep power-down (DEEPPWD); ADCAL (single-ended calibration) completes at once
and clears; ADEN sets ISR.ADRDY. The inputs: each channel converts its pin's voltage
(``CHANNEL_PINS``, from ``analog.AnalogPins``) to round(V / VDDA x 4096), at most 4095; ``inputs``
(channel -> code) overrides a channel with a code directly. Regular conversions: ADSTART with
CFGR.EXTEN = 0 converts the sequence of SQR1 (L + 1 channels, SQ1..SQ4) at once: DR gets the last
code, ISR.EOC and EOS are set, ADSTART clears; with EXTEN != 0 ADSTART arms the sequence for each
trigger of CFGR.EXTSEL. Injected conversions: JADSTART with JSQR.JEXTEN = 0 converts the JSQR
sequence (JL + 1 channels, JSQ1..JSQ4) into JDR1..JDR4 at once (JEOC, JEOS; JADSTART clears); with
JEXTEN != 0 it arms the sequence for each trigger of JSQR.JEXTSEL. A trigger is a timer's TRGO or
TRGO2 (``trigger``, from ``timers.Timer.trgo_listeners``; ``JEXTSEL_TRIGGERS``, ``EXTSEL_TRIGGERS``:
the ADC12 trigger tables of RM0440 for TIM1) and converts at its instant; JADSTP / ADSTP disarm.
Reading DR clears EOC; ISR flags are write-1-to-clear; the interrupt ADC1_2 (IRQ 18) is ISR & IER.
A trigger source, an offset (OFRx.OFFSETx_EN) or a sequence beyond 4 channels that is not modelled
is refused (an unmodelled access). SMPR1/2, CFGR2, the common CCR are storage. Not modelled:
conversion and calibration times (a conversion is instantaneous, at its trigger), the injected
queue (JQDIS), the analog watchdogs, oversampling, ADC2.
"""

from __future__ import annotations

from collections.abc import Mapping

from flexjoint.pil.peripherals.analog import VDDA_V, AnalogPins
from flexjoint.pil.peripherals.base import Clock, Peripheral, Unmodelled

ISR, IER, CR, CFGR, CFGR2, SMPR1, SMPR2, SQR1, DR, JSQR, JDR1 = (
    0x00, 0x04, 0x08, 0x0C, 0x10, 0x14, 0x18, 0x30, 0x40, 0x4C, 0x80,
)  # fmt: skip
OFR1 = 0x60
CCR = 0x308  # ADC12_CCR (common registers at 0x50000300)
ADRDY, EOC, EOS, JEOC, JEOS = 1 << 0, 1 << 2, 1 << 3, 1 << 5, 1 << 6
ADEN, ADSTART, JADSTART, ADSTP, JADSTP, ADVREGEN, DEEPPWD, ADCAL = (
    1 << 0, 1 << 2, 1 << 3, 1 << 4, 1 << 5, 1 << 28, 1 << 29, 1 << 31,
)  # fmt: skip
IRQ_ADC1_2 = 18
CHANNEL_PINS = {1: "PA0", 2: "PA1", 3: "PA2", 4: "PA3", 6: "PC0", 7: "PC1", 8: "PC2", 9: "PC3"}
"""ADC1_INx -> its pin (DS12288, the STM32G474's pin table)."""
JEXTSEL_TRIGGERS = {0: "TIM1_TRGO", 8: "TIM1_TRGO2"}
EXTSEL_TRIGGERS = {9: "TIM1_TRGO", 10: "TIM1_TRGO2"}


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
        JSQR: ("JSQR", 0),
        **{OFR1 + 4 * i: (f"OFR{i + 1}", 0) for i in range(4)},
        **{JDR1 + 4 * i: (f"JDR{i + 1}", 0) for i in range(4)},
        0x300: ("ADC12_CSR", 0),
        CCR: ("ADC12_CCR", 0),
    }

    def __init__(self, base: int, clock: Clock, pins: AnalogPins | None = None) -> None:
        self.pins = pins
        self.inputs: dict[int, int] = {}  # channel -> the 12-bit code it converts to (over its pin)
        super().__init__(base, clock)

    def reset(self) -> None:
        super().reset()
        self.conversions = 0
        self.injected_at: list[int] = []  # the cycles of the injected sequences converted (the last 64)

    def code(self, channel: int) -> int:
        """What ``channel`` converts to now."""
        if channel in self.inputs:
            return self.inputs[channel] & 0xFFF
        pin = CHANNEL_PINS.get(channel)
        if self.pins is None or pin is None:
            return 0
        return min(4095, round(self.pins.volts(pin) / VDDA_V * 4096))

    # ---- conversions ----

    def _regular(self) -> None:
        sqr1 = self.regs[SQR1]
        length = (sqr1 & 0xF) + 1
        for i in range(length):
            self.regs[DR] = self.code(sqr1 >> (6 + 6 * i) & 0x1F)
            self.conversions += 1
        self.regs[ISR] |= EOC | EOS

    def _injected(self) -> None:
        jsqr = self.regs[JSQR]
        for i in range((jsqr & 0x3) + 1):
            self.regs[JDR1 + 4 * i] = self.code(jsqr >> (9 + 6 * i) & 0x1F)
            self.conversions += 1
        self.regs[ISR] |= JEOC | JEOS
        self.injected_at = [*self.injected_at[-63:], self.clock.now]

    def trigger(self, source: str) -> None:
        """A timer's trigger output fired (``TIM1_TRGO``, ``TIM1_TRGO2``)."""
        cr = self.regs[CR]
        if not cr & ADEN:
            return
        jsqr, cfgr = self.regs[JSQR], self.regs[CFGR]
        if cr & JADSTART and jsqr >> 7 & 0x3 and JEXTSEL_TRIGGERS.get(jsqr >> 2 & 0x1F) == source:
            self._injected()
        if cr & ADSTART and cfgr >> 10 & 0x3 and EXTSEL_TRIGGERS.get(cfgr >> 5 & 0x1F) == source:
            self._regular()

    def irq_levels(self) -> Mapping[int, bool]:
        return {IRQ_ADC1_2: bool(self.regs[ISR] & self.regs[IER] & 0x7FF)}

    # ---- registers ----

    def on_read(self, offset: int, value: int) -> int:
        if offset == DR:
            self.regs[ISR] &= ~EOC
        return value

    def on_write(self, offset: int, old: int, value: int) -> int:
        if offset == ISR:
            return old & ~value
        if offset == CR:
            return self._control(old, value)
        if OFR1 <= offset < OFR1 + 16 and value >> 31 & 1:
            raise Unmodelled(f"write of 0x{value:X} to {self.register_name(offset)} (an offset: not modelled)")
        if offset == SQR1 and (value & 0xF) > 3:
            raise Unmodelled(f"write of 0x{value:X} to ADC1_SQR1 (a sequence of more than 4 conversions)")
        if offset == DR or JDR1 <= offset < JDR1 + 16:
            return old  # read-only
        return value

    def _control(self, old: int, value: int) -> int:
        value &= ~ADCAL  # calibration done at once
        if value & ADEN and not old & ADEN:
            self.regs[ISR] |= ADRDY
        if value & (ADSTP | JADSTP):  # stop: disarm (done at once)
            value &= ~((ADSTART | ADSTP) if value & ADSTP else 0) & ~((JADSTART | JADSTP) if value & JADSTP else 0)
        if value & ADSTART and value & ADEN and not old & ADSTART:
            cfgr = self.regs[CFGR]
            if not cfgr >> 10 & 0x3:
                self._regular()
                value &= ~ADSTART
            elif cfgr >> 5 & 0x1F not in EXTSEL_TRIGGERS:
                raise Unmodelled(f"write of 0x{value:X} to ADC1_CR (ADSTART on EXTSEL {cfgr >> 5 & 0x1F}: not modelled)")
        if value & JADSTART and value & ADEN and not old & JADSTART:
            jsqr = self.regs[JSQR]
            if not jsqr >> 7 & 0x3:
                self.regs[CR] = value
                self._injected()
                value &= ~JADSTART
            elif jsqr >> 2 & 0x1F not in JEXTSEL_TRIGGERS:
                raise Unmodelled(f"write of 0x{value:X} to ADC1_CR (JADSTART on JEXTSEL {jsqr >> 2 & 0x1F}: not modelled)")
        return value
