"""``mhmap config [--config FILE] [--set SECTION.KEY=VALUE ...]``: print the configuration a
command would run with, as TOML — a starting point for ``--config FILE``."""
from __future__ import annotations

from ..config_io import config_from_args, dump_toml


def run(args) -> int:
    print(dump_toml(config_from_args(args)), end="")
    return 0
