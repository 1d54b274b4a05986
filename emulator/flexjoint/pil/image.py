"""An ELF32 image as a flash programmer sees it: its loadable segments at their load addresses (the
``.data`` initialisers in flash, where the reset handler copies them from) and its symbols (for
naming the function of an address in error messages). The standard library only: the few fields of
the ELF header, program headers and the symbol table that this needs (System V ABI, ELF32, little
endian).
"""

from __future__ import annotations

import bisect
import struct
from dataclasses import dataclass, field
from pathlib import Path

from flexjoint.pil.errors import PilError

EM_ARM = 40
PT_LOAD = 1
SHT_SYMTAB = 2
STT_FUNC, STT_OBJECT = 2, 1
_MACHINES = {3: "x86", 62: "x86-64", 183: "AArch64", 243: "RISC-V", 8: "MIPS", 20: "PowerPC"}


@dataclass(frozen=True)
class Segment:
    address: int  # load (physical) address
    data: bytes


@dataclass(frozen=True)
class Image:
    path: Path
    entry: int
    segments: tuple[Segment, ...]
    _starts: list[int] = field(default_factory=list, repr=False)
    _symbols: list[tuple[int, int, str]] = field(default_factory=list, repr=False)  # (start, size, name)

    def word(self, address: int) -> int | None:
        """The 32-bit little-endian word the image puts at ``address``, or None if it puts none."""
        for seg in self.segments:
            if seg.address <= address and address + 4 <= seg.address + len(seg.data):
                off = address - seg.address
                return int.from_bytes(seg.data[off : off + 4], "little")
        return None

    def symbol_at(self, address: int) -> str:
        """``name+0xOFF`` of the function or object holding ``address`` (Thumb bit ignored), or ''."""
        address &= ~1
        i = bisect.bisect_right(self._starts, address) - 1
        if i >= 0:
            start, size, name = self._symbols[i]
            if address < start + max(size, 1):
                return f"{name}+0x{address - start:x}" if address != start else name
        return ""

    def address_of(self, name: str) -> int | None:
        """The address of a symbol (Thumb bit cleared), or None."""
        for start, _size, sym in self._symbols:
            if sym == name:
                return start
        return None


def load(path: Path) -> Image:
    """Reads an ARM ELF32 executable; PilError (one line) when it is missing or not one."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise PilError(f"image {path}: {err.strerror or err}") from None
    if raw[:4] != b"\x7fELF" or len(raw) < 20:
        raise PilError(f"image {path}: not an ELF file")
    machine = int.from_bytes(raw[18:20], "little" if raw[5] == 1 else "big")  # the same place in ELF32 and ELF64
    if machine != EM_ARM:
        raise PilError(f"image {path}: not an ARM image (ELF machine {_MACHINES.get(machine, machine)})")
    if raw[4] != 1 or raw[5] != 1:
        raise PilError(f"image {path}: not a 32-bit little-endian ELF (an ARM Cortex-M image is)")
    if len(raw) < 52:
        raise PilError(f"image {path}: truncated ELF header")
    e_type, _machine, _v, e_entry, e_phoff, e_shoff, _f, _eh, e_phentsize, e_phnum, e_shentsize, e_shnum, _shstr = (
        struct.unpack_from("<HHIIIIIHHHHHH", raw, 16)
    )
    if e_type != 2:
        raise PilError(f"image {path}: not an executable (ELF type {e_type}; an object file or library?)")
    segments: list[Segment] = []
    try:
        for i in range(e_phnum):
            p_type, p_offset, _vaddr, p_paddr, p_filesz, _memsz, _flags, _align = struct.unpack_from(
                "<IIIIIIII", raw, e_phoff + i * e_phentsize
            )
            if p_type == PT_LOAD and p_filesz > 0:
                data = raw[p_offset : p_offset + p_filesz]
                if len(data) != p_filesz:
                    raise PilError(f"image {path}: segment {i} lies beyond the end of the file")
                segments.append(Segment(p_paddr, data))
        symbols = _symbols(raw, e_shoff, e_shentsize, e_shnum)
    except struct.error:
        raise PilError(f"image {path}: truncated ELF headers") from None
    symbols.sort()
    return Image(path, e_entry, tuple(segments), [s[0] for s in symbols], symbols)


def _symbols(raw: bytes, shoff: int, shentsize: int, shnum: int) -> list[tuple[int, int, str]]:
    sections = [struct.unpack_from("<IIIIIIIIII", raw, shoff + i * shentsize) for i in range(shnum)]
    out: list[tuple[int, int, str]] = []
    for _name, sh_type, _fl, _addr, offset, size, link, _info, _al, entsize in sections:
        if sh_type != SHT_SYMTAB or entsize < 16 or link >= len(sections):
            continue
        str_off = sections[link][4]
        for j in range(size // entsize):
            st_name, st_value, st_size, st_info, _other, _shndx = struct.unpack_from("<IIIBBH", raw, offset + j * entsize)
            if st_info & 0xF not in (STT_FUNC, STT_OBJECT) or st_name == 0:
                continue
            end = raw.index(b"\0", str_off + st_name)
            out.append((st_value & ~1, st_size, raw[str_off + st_name : end].decode(errors="replace")))
    return out
