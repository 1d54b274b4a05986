"""The ``flexjoint`` commands, one module each (python-can style): ``add_parser(sub)`` adds the command's
parser to the subparsers of ``flexjoint`` and sets its ``run(args) -> exit status`` as the default
``run``. ``cli.main`` is the one dispatch. Heavy imports stay inside ``run``."""

COMMANDS = (
    "sim",
    "hil",
    "report",
    "lcm_spy",
    "monitor",
    "compare",
    "campaign",
    "tune",
    "params",
    "busload",
    "bench",
    "hil_bench",
    "vcan_run",
    "bridge",
    "drive",
    "decode",
)
"""The modules of this package, in the order ``flexjoint --help`` lists them."""
