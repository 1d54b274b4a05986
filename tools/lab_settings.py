#!/usr/bin/env python3
"""Prints a scenario's drive settings as a C table, for firmware/ports/qemu-mps2/bench.c.

Every parameter whose value differs from fj_config_default(), as its wire value (enumerations
and booleans by index), in the core's table order. bench.c hashes the whole configuration and
`flexjoint bench` compares that hash with the lab scenario's, so a stale table is caught.

    tools/lab_settings.py lab --write firmware/ports/qemu-mps2/bench.c   # replaces lab_settings[] there
"""

from __future__ import annotations

import sys

from flexjoint import core
from flexjoint.runs import scenario


def table(name: str) -> list[str]:
    cfg = scenario.load(name).drive_config()
    default = core.Config()
    lines = ["static const bench_setting_t lab_settings[] = {"]
    for key in core.params():
        value, base = cfg.get(key), default.get(key)
        if value != base:
            text = f"{value:.9g}"  # 9 digits give the float back exactly
            text += "" if any(c in text for c in ".en") else ".0"
            lines.append(f'    {{"{key}", {text}F}},')
    return [*lines, "};"]


def main(argv: list[str]) -> int:
    name = argv[0] if argv and not argv[0].startswith("--") else "lab"
    lines = table(name)
    if "--write" not in argv:
        print("\n".join(lines))
        return 0
    path = argv[argv.index("--write") + 1]
    text = open(path).read()
    start = text.index(lines[0])
    end = text.index("};", start) + 2
    with open(path, "w") as f:
        f.write(text[:start] + "\n".join(lines) + text[end:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
