"""Host tooling, never imported by the emulator: the Cortex-M4F benchmark, the UML vcan launcher, the
timing bench over vcan."""
