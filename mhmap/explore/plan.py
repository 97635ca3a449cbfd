"""A fixed plan of moves, driven through the same Body protocol as the Explorer.

Diagnostic walks (``mhmap walk``, the Bullet experience source) give the body a string of
'f'/'b' actions instead of a frontier to reach. :func:`follow_plan` is their loop: the planned
action, or the other one when the back-off before a dead end (5.11.1,
:class:`mhmap.control.backoff.StallBackoff`) says so; the body's feelings collected in order.
"""
from __future__ import annotations

from ..body import Felt, Move
from ..control.backoff import StallBackoff


def follow_plan(body, plan: str, backoff: StallBackoff, pose_of=None, on_step=None, before_step=None,
                stop_on_stall: bool = False) -> list[tuple[str, Move, Felt]]:
    """Make the moves of ``plan`` on a started ``body``; returns (planned, move, felt) per step.
    ``pose_of()`` gives the brain's pose estimate after a step (for the back-off's place);
    ``before_step(index)`` and ``on_step(index, planned, move, felt)`` are called around every
    step; with ``stop_on_stall`` the plan ends at the first stalled step."""
    if any(c not in "fb" for c in plan):
        raise ValueError(f"plan must be a string of 'f' and 'b', got {plan!r}")
    out = []
    for i, planned in enumerate(plan):
        move = Move(backoff.action(planned))
        if before_step is not None:
            before_step(i)
        felt = body.move(move)
        backoff.record(planned, move.direction, felt.status, felt.info.get("stages", {}),
                       pose_of() if pose_of is not None else (0.0, 0.0, 0.0))
        out.append((planned, move, felt))
        if on_step is not None:
            on_step(i, planned, move, felt)
        if stop_on_stall and felt.status == "stalled":
            break
    return out
