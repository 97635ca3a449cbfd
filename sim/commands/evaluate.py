"""``mhmap evaluate RUN_DIR --world W``."""
from __future__ import annotations

import json

from sim.evaluate import evaluate


def run(args) -> int:
    res = evaluate(args.run_dir, args.world)
    if args.json:
        print(json.dumps(res, indent=1, default=str))
    else:
        width = max(map(len, res))
        for k, v in res.items():
            print(f"{k:{width}s} {v}")
    return 0
