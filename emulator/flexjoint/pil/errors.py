"""The one error of ``flexjoint pil``: bad input (an image that is missing, not ARM, for another board)
or an image that does what the models do not cover (an unmodelled peripheral access, a fault).
A kind of ``EmulatorError``, so the command line reports it as one line with exit status 2."""

from __future__ import annotations

from flexjoint.runs.emulator import EmulatorError


class PilError(EmulatorError):
    """One line: what went wrong, with the address and the instruction where the image is concerned."""
