"""``mhmap evaluate RUN_DIR --world W``."""
from __future__ import annotations

import json

from mhmap.cli import UserError
from sim.evaluate import RunError, evaluate


def run(args) -> int:
    try:
        res = evaluate(args.run_dir, args.world)
    except RunError as exc:
        raise UserError(str(exc)) from None
    if args.json:
        print(json.dumps(res, indent=1, default=str))
    else:
        for k, v in res.items():
            print(f"{k:18s} {v}")
    return 0
