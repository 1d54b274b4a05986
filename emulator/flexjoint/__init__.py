"""flexjoint: plant emulator, closed-loop bench and tools around the C99 controller core."""

__version__ = "0.1.0"
