"""Navigation on the map (section 1.3: "... and can then be sent to a place on its map").

A :class:`Navigator` continues an exploration's loop — the same body, mapper and felt landmarks
— towards one target point of the map frame: each move is planned on the most probable
hypothesis' skeleton graph (:class:`~mhmap.explore.planner.RoutePlanner`, re-planned after
every node while the mapper keeps relocalizing the robot), and the trip ends when the leading
tip is believed within ``arrive_tol`` (along the route) of the target (``arrived``), when the
leading tip stalls at a dead end within ``explained`` of it (``arrived``: the target lies at or
beyond the end of the pipe), when it stalls elsewhere or both clearing moves lead into felt dead
ends (``stuck``), or the budget is spent. As in exploration, a tip standing at a felt dead end
does not lead a clearing move: the other tip clears the junction instead.
"""
from __future__ import annotations

import numpy as np

from ..body import Move
from .frontier import hypotheses
from .planner import RoutePlanner

NAV_EXITS = ("arrived", "stuck", "budget")


class Navigator:
    """Drive an explored robot to ``target`` (x, y in the map frame); see the module doc."""

    def __init__(self, explorer, target):
        self.ex = explorer
        self.target = np.asarray(target, float).reshape(2)
        self.steps: list[dict] = []
        self.exit_reason: str | None = None
        self.first_node = len(explorer.nodes)
        self.lead = "f"
        self.stalls = 0

    def tips(self) -> tuple[np.ndarray, np.ndarray]:
        """Believed (tail, head) positions in the most probable hypothesis."""
        body = self.ex.body_world(hypotheses(self.ex.mapper)[0])
        return body[0], body[-1]

    def believed_tip(self) -> np.ndarray:
        tail, head = self.tips()
        return head if self.lead == "f" else tail

    def step(self) -> dict | None:
        if self.exit_reason is not None:
            return None
        ex, cfg = self.ex, self.ex.ecfg
        view = hypotheses(ex.mapper)[0]
        plan = RoutePlanner(view, ex.last.node, ex.body_local(), cfg).plan(self.target)
        if plan.kind in ("ahead", "behind") and plan.remaining <= cfg.arrive_tol:
            self.lead = plan.move.direction
            self.exit_reason = "arrived"
            return None
        if plan.kind.startswith("clear"):
            # as the explorer: a tip standing at a felt dead end does not lead a clearing move
            # (closer than in exploration: a trip may end right at the dead end)
            plan = ex.avoiding(plan, ex.blocked_directions(near=cfg.at_dead_end))
            if plan is None:
                self.exit_reason = "stuck"
                return None
        if plan.kind in ("ahead", "behind"):
            self.lead = plan.move.direction
        move = plan.move
        felt = ex.body.move(move)
        ex.absorb(felt)
        rec = {"step": len(self.steps), "plan": plan.kind, "action": move.direction, "steer": move.steer,
               "status": felt.status, "remaining": None if np.isnan(plan.remaining) else round(float(plan.remaining), 3),
               "nodes": len(ex.nodes)}
        self.steps.append(rec)
        self.stalls = self.stalls + 1 if felt.status == "stalled" else 0
        if self.stalls >= max(ex.ecfg.backoff_after, 1):
            near = np.hypot(*(self.believed_tip() - self.target)) <= cfg.explained
            self.exit_reason = "arrived" if near and plan.kind in ("ahead", "behind") else "stuck"
        return rec

    def run(self, max_steps: int, on_step=None) -> str:
        from .explorer import run_loop
        return run_loop(self, max_steps, None, on_step)

    def move_log(self) -> list:
        return [Move(r["action"], r["steer"]) for r in self.steps]
