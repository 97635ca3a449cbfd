"""``mhmap bench WHAT``: dispatch to ``sim.bench.WHAT`` (needs the body) or ``mhmap.bench.WHAT``."""
from __future__ import annotations

import importlib


def run(args) -> int:
    for pkg in ("sim.bench", "mhmap.bench"):
        try:
            mod = importlib.import_module(f"{pkg}.{args.what}")
        except ModuleNotFoundError as exc:
            if exc.name in (f"{pkg}.{args.what}", pkg):
                continue
            raise
        return int(mod.main(args) or 0)
    from mhmap.errors import UserError
    raise UserError(f"no benchmark named {args.what!r} in this build")
