"""``mhmap navigate RUN_DIR --to X Y --out NAV_DIR`` (or ``--to-terminal ID``, ``--list-terminals``):
drive an explored robot to a place on its map (:mod:`sim.navigation`)."""
from __future__ import annotations

from mhmap.errors import UserError


def run(args) -> int:
    from sim.navigation import map_terminals, navigate_run
    if args.list_terminals:
        for i, (x, y) in enumerate(map_terminals(args.run_dir)):
            print(f"{i}\t{x:.3f}\t{y:.3f}")
        return 0
    if not args.out:
        raise UserError("navigate: --out NAV_DIR is required")
    r = navigate_run(args.run_dir, args.out, target=args.to, terminal=args.to_terminal, max_steps=args.max_steps)
    print(f"navigate: {r['exit_reason']} after {r['moves']} moves; {r['lead']} believed {r['believed_error']:.2f} m "
          f"from the target, truly {r['arrival_error']:.2f} m -> {args.out}")
    return 0
