"""The NUCLEO-G474RE as the image sees it: which models sit at which addresses (RM0440 "Memory map and
register boundary addresses"), the clock they share and the machine around them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from flexjoint.pil.fdcan import SRAMCAN_BASE, SRAMCAN_SIZE, Fdcan, WireFrame
from flexjoint.pil.image import Image
from flexjoint.pil.machine import SCS_BASE, EventSource, Machine, Region
from flexjoint.pil.peripherals.adc import Adc12
from flexjoint.pil.peripherals.base import Clock, Peripheral
from flexjoint.pil.peripherals.gpio import Gpio
from flexjoint.pil.peripherals.rcc import Flash, Pwr, Rcc
from flexjoint.pil.peripherals.system import Scs
from flexjoint.pil.peripherals.timers import ADVANCED, BASIC, GENERAL, Timer

RCC_BASE, PWR_BASE, FLASH_IF_BASE = 0x4002_1000, 0x4000_7000, 0x4002_2000
GPIO_BASES = {"A": 0x4800_0000, "B": 0x4800_0400, "C": 0x4800_0800}
TIM1_BASE, TIM2_BASE, TIM3_BASE, TIM6_BASE = 0x4001_2C00, 0x4000_0000, 0x4000_0400, 0x4000_1000
ADC12_BASE = 0x5000_0000
IRQ_TIM6_DAC = 54


@dataclass
class Board:
    """The models of one board and the machine running the image on them."""

    clock: Clock
    scs: Scs
    rcc: Rcc
    gpio: dict[str, Gpio]
    tim6: Timer
    timers: dict[str, Timer]  # TIM1 (the PWM), TIM2, TIM3 (the encoders): drive mode
    adc: Adc12
    fdcan: Fdcan
    machine: Machine


def build(image: Image, frame_cycles: int, on_transmit: Callable[[WireFrame], None], sources: list[EventSource]) -> Board:
    """The board around ``image``: FDCAN1 sends its frames to ``on_transmit`` (each taking
    ``frame_cycles``); ``sources``: the other event sources of the run (the CAN wire)."""
    clock = Clock()
    scs = Scs(SCS_BASE, clock)
    rcc = Rcc(RCC_BASE, clock)
    gpio = {port: Gpio(port, base, clock) for port, base in GPIO_BASES.items()}
    tim6 = Timer("TIM6", TIM6_BASE, clock, BASIC, irq=IRQ_TIM6_DAC)
    timers = {
        "TIM1": Timer("TIM1", TIM1_BASE, clock, ADVANCED),
        "TIM2": Timer("TIM2", TIM2_BASE, clock, GENERAL, bits=32),
        "TIM3": Timer("TIM3", TIM3_BASE, clock, GENERAL),
    }
    fdcan = Fdcan(clock, frame_cycles, on_transmit)
    adc = Adc12(ADC12_BASE, clock)
    peripherals: list[Peripheral] = [
        rcc,
        Pwr(PWR_BASE, clock),
        Flash(FLASH_IF_BASE, clock),
        *gpio.values(),
        tim6,
        *timers.values(),
        fdcan,
        adc,
    ]
    ram = Region(SRAMCAN_BASE, SRAMCAN_SIZE, "SRAMCAN", fdcan.ram_read, fdcan.ram_write)
    machine = Machine(image, clock, scs, peripherals, regions=[ram], sources=sources)
    return Board(clock, scs, rcc, gpio, tim6, timers, adc, fdcan, machine)
