"""The Explorer: the robot loop, owned by the brain (sections 1.3 and 9; DESIGN.md).

``Explorer.step()`` is one turn of the loop: read the hypotheses' frontier, choose the target and
the move towards it, act, sense the sweep pair and add it to the map, then judge what the move
told (a dead end, a blocked place, a target that cannot be reached). It is run online: the map
that decides the next move already holds every node felt so far.

The explorer never reads ground truth: its inputs are the body's :class:`~mhmap.body.Felt`
(statuses, sweeps, own motion estimates) and the mapper's hypotheses.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace

import numpy as np

from ..body import Felt, Move
from ..config import MhmapConfig
from ..control.backoff import StallBackoff
from ..geometry.poses import inverse, transform_points
from ..mapping.skeleton import SkeletonError
from .frontier import ENDS, Frontier, Landmark, body_points, frontiers, hypotheses, landmark_points, terminals, within
from .planner import Plan, RoutePlanner
from .probes import feature_landmarks, probe_frontiers
from ..sensing.held_joints import with_held_means

log = logging.getLogger(__name__)

def run_loop(stepper, max_steps: int | None = None, max_minutes: float | None = None, on_step=None) -> str:
    """Call ``stepper.step()`` until its ``exit_reason`` is set, or set it to 'budget' when
    ``max_steps`` moves or ``max_minutes`` of wall time are spent (Explorer and Navigator)."""
    t0 = time.perf_counter()
    while stepper.exit_reason is None:
        if max_steps is not None and len(stepper.steps) >= max_steps:
            stepper.exit_reason = "budget"
            break
        if max_minutes is not None and (time.perf_counter() - t0) / 60.0 >= max_minutes:
            stepper.exit_reason = "budget"
            break
        rec = stepper.step()
        if rec is not None and on_step is not None:
            on_step(stepper, rec)
    return stepper.exit_reason


@dataclass
class Choice:
    """The chosen target frontier, its route cost and the plan towards it."""
    frontier: Frontier
    cost: float
    plan: Plan


class Explorer:
    """Frontier exploration of a pipe network with one body and one (multi-hypothesis) mapper.

    ``begin()`` anchors and takes the first sweep pair; each ``step()`` makes one move and
    returns its record (None once ``exit_reason`` is set); ``run()`` steps until done or out of
    budget. ``nodes`` holds every NodeRecord felt (the experience), ``steps`` the per-move log."""

    def __init__(self, body, mapper, sensor, cfg: MhmapConfig | None = None):
        self.cfg = cfg or MhmapConfig()
        self.ecfg = self.cfg.explore
        self.attach(body, sensor)
        self.mapper = mapper
        self.nodes: list = []
        self.steps: list[dict] = []
        self.landmarks: list[Landmark] = []
        self.memory: list[Landmark] = []         # frontiers seen, kept until the body has lain over them
        self.features: list[Landmark] = []       # confident swellings felt (probes, mhmap.explore.probes)
        self.target: tuple | None = None
        self.target_since: int = 0
        self.budget_since: int = 0               # the step the target budget (target_moves) counts from ...
        self.budget_xy: np.ndarray | None = None  # ... and where the target stood then
        self.clearing: str | None = None         # the clearing move chosen for the current target
        self.reclears = 0                        # extra clearings made for the current target
        self.turns_kept = 0                      # steered moves repeated for the current target
        self.forced: list[str] = []              # extra clearing moves still to make
        self.backoff = self._new_backoff()
        self.exit_reason: str | None = None
        self.timings = {"body": 0.0, "sensing": 0.0, "mapping": 0.0, "deciding": 0.0}

    # ------------------------------------------------------------------ plumbing
    def attach(self, body, sensor) -> None:
        """(Re-)attach the body and sensor (they are not part of a checkpoint)."""
        self.body, self.sensor = body, sensor

    def __getstate__(self):
        st = dict(self.__dict__)
        st["body"] = st["sensor"] = None
        return st

    def __setstate__(self, st):
        st.setdefault("features", [])            # checkpoints from before the probes
        st.setdefault("budget_since", st.get("target_since", 0))   # ... and before the target budget's restart
        st.setdefault("budget_xy", None)
        self.__dict__.update(st)

    def _new_backoff(self) -> StallBackoff:
        return StallBackoff(self.ecfg.backoff_after, self.ecfg.backoff_max)

    @property
    def last(self):
        return self.nodes[-1]

    def begin(self) -> Felt:
        """Anchor at the start and feel the first sweep pair."""
        if self.nodes:
            raise RuntimeError("Explorer.begin: already begun")
        t0 = time.perf_counter()
        felt = self.body.start()
        self.timings["body"] += time.perf_counter() - t0
        if not felt.nodes:
            raise RuntimeError("Explorer.begin: the body took no sweeps at the start")
        self.mapper.set_origin(np.asarray(self.body.meta()["start"], float))
        self.absorb(felt)
        return felt

    def absorb(self, felt: Felt) -> list:
        """Sense every node of a move and add it to the map, in order; returns the hypotheses
        after it (most probable first)."""
        for raw in felt.nodes:
            rec = with_held_means(raw)                   # the held joints read once (σ > 0)
            t0 = time.perf_counter()
            sensed = self.sensor.process(rec)
            t1 = time.perf_counter()
            self.mapper.add_node(rec, sensed)
            self.timings["sensing"] += t1 - t0
            self.timings["mapping"] += time.perf_counter() - t1
            self.nodes.append(raw)
            self._feel(rec, sensed)
        views = hypotheses(self.mapper)
        self._remember(views)
        return views

    def _feel(self, rec, sensed) -> None:
        """Keep the node's confident swellings, once per place of the most probable map."""
        new = feature_landmarks(rec, sensed, self.cfg.robot, self.cfg.gpac, self.ecfg.probe_confidence)
        if not new:
            return
        ml = hypotheses(self.mapper)[0]
        known = landmark_points(ml, self.features)
        for f in new:
            xy = f.world(ml)
            if xy is not None and not within(known, xy, self.ecfg.same):
                self.features.append(f)
                known = np.vstack([known, xy[None]])

    # ------------------------------------------------------------------ remembered frontiers
    def _remember(self, views) -> None:
        """Keep every frontier seen until the body has lain over it while the most probable map
        covers it, or a landmark explains it: a side arm's spur can flicker out of the skeleton
        between two nodes (seen on the way out, gone on the next sweep), and must not be
        forgotten for that; nor when the head has just entered the arm but the short new branch
        was merged back into its parent (8.12) — the body lies over the spot and no map shows the
        arm (T_bottom s2 with the motion-fit gain of LocalizeConfig.fit_sigma_theta: the lower
        arm was never mapped)."""
        ml = views[0]
        e = self.ecfg
        body = self.body_world(ml)
        try:
            skel = ml.map.skeleton_points()[0]
        except SkeletonError:
            skel = np.zeros((0, 2))
        keep = []
        for m in self.memory:
            xy = m.world(ml)
            if xy is None or (within(body, xy, e.memory_checked) and within(skel, xy, e.memory_checked)):
                continue          # the body lies there now and the map has it: it has been checked
            keep.append(m)
        self.memory = keep
        known = [m.world(ml) for m in self.memory]
        for f in frontiers(views, self.landmarks, explained=e.explained, same=e.same, min_weight=e.min_weight):
            if any(k is not None and np.hypot(*(k - np.asarray(f.xy))) <= e.same for k in known):
                continue
            self.memory.append(self._here("seen", ml, f.xy))
            known.append(np.asarray(f.xy, float))

    def _here(self, kind: str, view, xy) -> Landmark:
        """A landmark at world ``xy`` (as hypothesis ``view`` has it), kept in the latest node's frame."""
        local = transform_points(inverse(view.map.node_pose(self.last.node)), np.asarray(xy, float))[0]
        return Landmark(kind, int(self.last.node), (float(local[0]), float(local[1])))

    # ------------------------------------------------------------------ the loop
    def step(self) -> dict | None:
        """One move of the exploration (see the module docstring)."""
        if self.exit_reason is not None:
            return None
        t0 = time.perf_counter()
        views = hypotheses(self.mapper)
        choice = self.choose(views)
        self.timings["deciding"] += time.perf_counter() - t0
        if choice is None:
            self.exit_reason = "stuck" if self._unreached(views) else "complete"
            return None
        if self.forced:           # an extra clearing move after an oscillation (see judge)
            choice = Choice(choice.frontier, choice.cost, replace(choice.plan, move=Move(self.forced.pop(0), "straight"),
                                                                 kind="reclear"))
        move = self._backed_off(choice.plan.move)
        t1 = time.perf_counter()
        felt = self.body.move(move)
        self.timings["body"] += time.perf_counter() - t1
        views = self.absorb(felt)
        gap = self._tip_gap(move.direction, choice.frontier.xy, views[0])
        event = self.judge(move, felt, choice, views, gap)
        return self._record(choice, move, felt, event, views, gap)

    def run(self, max_steps: int | None = None, max_minutes: float | None = None, on_step=None) -> str:
        """Step until the exploration ends or the budget is spent; returns the exit reason.
        ``on_step(explorer, record)`` is called after every move (progress, checkpoints)."""
        return run_loop(self, max_steps, max_minutes, on_step)

    # ------------------------------------------------------------------ deciding
    def body_local(self) -> np.ndarray:
        """The latest rest posture's joint points in its own GPAC frame (tail first)."""
        if getattr(self, "_body_of", None) != self.last.node:
            self._body_of = self.last.node
            self._body = body_points(self.last.rest_phi, self.cfg.robot, self.cfg.gpac)
        return self._body

    def body_world(self, view) -> np.ndarray:
        """The latest rest posture's joint points in the world, as hypothesis ``view`` has it."""
        return transform_points(view.map.node_pose(self.last.node), self.body_local())

    def open_frontiers(self, views=None) -> list[Frontier]:
        """The hypotheses' frontiers, and the remembered ones no map shows any more (owned by
        the most probable hypothesis, weight ``memory_weight``) unless a landmark explains them;
        then the probes of the most probable map (:mod:`mhmap.explore.probes`)."""
        e = self.ecfg
        views = hypotheses(self.mapper) if views is None else views
        out = frontiers(views, self.landmarks, explained=e.explained, same=e.same, min_weight=e.min_weight)
        if e.probe_weight >= e.min_weight:
            taken = np.array([f.xy for f in out]).reshape(-1, 2)
            out += [p for p in probe_frontiers(views[0], self.features, self.landmarks, e)
                    if not within(taken, p.xy, e.same)]
        marks = landmark_points(views[0], self.landmarks, ENDS)
        given = landmark_points(views[0], self.landmarks, ("gave_up",))
        for m in (self.memory if e.memory_weight >= e.min_weight else []):
            xy = m.world(views[0])
            if xy is None or any(np.hypot(*(np.asarray(f.xy) - xy)) <= e.same for f in out):
                continue
            if within(marks, xy, e.explained) or within(given, xy, e.same):
                continue
            out.append(Frontier(tuple(float(v) for v in xy), e.memory_weight, views[0].id, ()))
        return out

    def choose(self, views) -> Choice | None:
        """The nearest frontier by the leading tip's travel along its owner hypothesis'
        skeleton graph (clearing moves included; a disputed frontier credited
        ``dispute_bonus``), keeping the current target unless another is ``switch_margin``
        nearer; and the plan towards it. Frontiers that cannot be reached the
        way the plan needs (a direction already ended in a dead end for this target) are given up."""
        for _ in range(8):
            fronts = self.open_frontiers(views)
            if not fronts:
                return None
            planners = {}
            body = self.body_local()
            scored = []
            opens = [f.xy for f in fronts]
            for f in fronts:
                if f.owner not in planners:
                    view = next(v for v in views if v.id == f.owner)
                    planners[f.owner] = RoutePlanner(view, self.last.node, body, self.ecfg, opens)
                plan = planners[f.owner].plan(f.xy, self.ecfg.probe_clearance if f.kind == "probe" else None)
                cost = plan.travel - (self.ecfg.dispute_bonus if f.disputed else 0.0)
                if plan.kind == "behind" and plan.travel <= self.ecfg.tip_zone:
                    # the tail already stands at this frontier (the start region behind the body):
                    # settle it now rather than cross the whole map back to it at the end
                    cost -= self.ecfg.tip_zone
                scored.append((cost, f, plan))
            best_cost, best, plan = min(scored, key=lambda c: c[0])
            if self.target is not None:
                # the current target's successor: the frontier nearest where it was
                d = [np.hypot(*(np.asarray(f.xy) - self.target)) for _, f, _ in scored]
                j = int(np.argmin(d))
                if d[j] <= self.ecfg.same_target and scored[j][0] <= best_cost + self.ecfg.switch_margin:
                    best_cost, best, plan = scored[j]
            self._retarget(best)
            plan = self._keep_turning(plan)
            plan = self.avoiding(plan, self.blocked_directions(views))
            if plan is not None:
                return Choice(best, float(best_cost), plan)
            self._give_up(best, views)
        return None

    def _retarget(self, f: Frontier) -> None:
        xy = np.asarray(f.xy, float)
        if self.budget_xy is None or np.hypot(*(xy - self.budget_xy)) > self.ecfg.target_progress:
            # a new target, or the same one moved on (a terminal receding as the map grows, not
            # a chase that goes nowhere): its budget of target_moves starts again
            self.budget_since = len(self.steps)
            self.budget_xy = xy
        if self.target is None or np.hypot(*(xy - self.target)) > self.ecfg.same_target:
            self.target_since = len(self.steps)
            self.clearing = None
            self.reclears = 0
            self.turns_kept = 0
        self.target = xy

    def blocked_directions(self, views=None, near: float | None = None) -> set:
        """Directions whose leading tip stands within ``near`` (default ``explained``: the
        dead end's terminal is closed anyway) of a felt dead end or blocked place, in the most
        probable hypothesis: moving that way would only stall again."""
        views = hypotheses(self.mapper) if views is None else views
        marks = landmark_points(views[0], self.landmarks, ("dead", "blocked"))
        body = self.body_world(views[0])
        radius = self.ecfg.explained if near is None else near
        return {d for d, tip in (("f", body[-1]), ("b", body[0])) if within(marks, tip, radius)}

    def avoiding(self, plan: Plan, blocked: set) -> Plan | None:
        """The plan, or its other clearing move when this one's leading tip stands at a dead
        end; None when no way is left."""
        if plan.kind.startswith("clear"):
            # keep clearing the way first chosen for this target (the exit point can sit near
            # mid-body, where the planner's choice would flip from move to move)
            order = [plan.move.direction, "f" if plan.move.direction == "b" else "b"]
            if self.clearing in order:
                order.remove(self.clearing)
                order.insert(0, self.clearing)
            for d in order:
                if d not in blocked:
                    self.clearing = d
                    steer = plan.clear_steers[0 if d == "f" else 1] if plan.clear_steers else "straight"
                    return Plan(Move(d, steer), "clear-tail" if d == "f" else "clear-head", plan.route, plan.remaining,
                                clear_steers=plan.clear_steers)
            return None
        return plan if plan.move.direction not in blocked else None

    def _keep_turning(self, plan: Plan) -> Plan:
        """A tip that was just steered into an arm is not called back at once: right after the
        turn, a map that places the body a little too far along the pipe sees the tip past the
        junction and asks to clear it, and the next turn lands in the same place (the cross's
        seed 4: back and forth at the mouth until given up). The steered move is made once more
        (``keep_turns`` per target) before a clearing the other way is believed."""
        last = self.steps[-1] if self.steps else None
        if last is None or not plan.kind.startswith("clear") or self.turns_kept >= self.ecfg.keep_turns:
            return plan
        if last["plan"] not in ("ahead", "behind") or last["steer"] == "straight" or last["status"] != "ok" \
                or last.get("backoff") or last["step"] < self.target_since or plan.move.direction == last["action"]:
            return plan
        self.turns_kept += 1
        return Plan(Move(last["action"], last["steer"]), last["plan"], plan.route, plan.remaining, plan.travel)

    def _unreached(self, views) -> bool:
        """Does a frontier given up, or a stall away from any terminal, still stand on a map
        (a terminal of a hypothesis of weight ≥ ``min_weight`` within ``same`` of a
        ``gave_up`` landmark, or any ``blocked`` one)? A given-up phantom end that no map
        shows any more does not make the exploration ``stuck``."""
        e = self.ecfg
        if any(m.kind == "blocked" for m in self.landmarks):
            return True
        for v in views:
            if v.share < e.min_weight:
                continue
            given = landmark_points(v, self.landmarks, ("gave_up",))
            if any(within(given, t, e.same) for t in terminals(v)):
                return True
        return False

    def _give_up(self, f: Frontier, views) -> None:
        """A frontier not reached is closed by a landmark there: ``gave_up`` (the exploration
        ends ``stuck``), or ``probed`` for a probe the body could not turn into (no arm)."""
        kind = "probed" if f.kind == "probe" else "gave_up"
        self.landmarks.append(self._here(kind, next(v for v in views if v.id == f.owner), f.xy))
        log.info("explore: gave up the frontier at (%.2f, %.2f)", *f.xy)
        self.target = None

    def _backed_off(self, move: Move) -> Move:
        taken = self.backoff.action(move.direction)
        return move if taken == move.direction else Move(taken, "straight")

    # ------------------------------------------------------------------ judging
    def judge(self, move: Move, felt: Felt, choice: Choice, views, gap: float) -> str | None:
        """Dead ends from stalls that survived the back-off; targets without progress. ``gap``:
        the leading tip's distance to the target after the move (:meth:`_tip_gap`)."""
        planned = choice.plan.move.direction
        pose = self.mapper.poses[-1]
        self.backoff.record(planned, move.direction, felt.status, felt.info.get("stages", {}), pose)
        b = self.backoff
        event = None
        if felt.status == "stalled" and move.direction == planned and b.after is not None \
                and b.stalls >= b.after and b.backoffs >= b.max_here and not b.pending:
            event = self._landmark_at_tip(move.direction, views[0])
            self.backoff = self._new_backoff()
        e = self.ecfg
        kept = len(self.steps) + 1 - max(self.target_since, self.budget_since)
        # the directions of this target's own moves that went (back-offs and stalls left out)
        went = [r["action"] for r in self.steps[self.target_since:] if r["status"] != "stalled" and not r.get("backoff")]
        if felt.status != "stalled" and move.direction == planned:
            went.append(move.direction)
        went = went[-e.give_up_moves:]
        flips = sum(a != b for a, b in zip(went, went[1:]))
        if event is None and choice.frontier.kind == "probe" and self._steered_in_vain(move, gap) >= e.probe_moves:
            # steered at the probe this often without getting nearer and the map shows no arm
            # there: none to turn into
            self._give_up(choice.frontier, views)
            event = "probed"
        if event is None and kept >= e.target_moves:
            # a target chased this long, since it last moved on (see _retarget), is not reached
            # by this map (the moves keep undoing each other over longer legs than the
            # oscillation test sees)
            self._give_up(choice.frontier, views)
            event = "gave_up"
        if event is None and not self.forced and len(went) >= e.give_up_moves:
            if flips >= e.give_up_moves - 2:      # going back and forth: f b f b ...
                if self.reclears < e.reclears:
                    # oscillating at a junction's mouth (a turn tried from too close): clear
                    # further the way the tip last backed out, then try again
                    last_clear = next((r["action"] for r in reversed(self.steps) if r["plan"].startswith("clear")),
                                      "b" if planned == "f" else "f")
                    self.forced = [last_clear] * e.reclear_moves
                    self.reclears += 1
                    self.target_since = len(self.steps) + 1
                    event = "reclear"
                else:
                    self._give_up(choice.frontier, views)
                    event = "gave_up"
        return event

    def _tip_gap(self, direction: str, xy, view) -> float:
        """The leading tip's distance [m] to ``xy`` after a move in ``direction``, as the most
        probable map ``view`` places the latest rest posture."""
        body = self.body_world(view)
        tip = body[-1] if direction == "f" else body[0]
        return float(np.hypot(*(tip - np.asarray(xy, float))))

    def _steered_in_vain(self, move: Move, gap: float) -> int:
        """Steered moves towards the current target (this one included, ``gap`` after it) that
        did not bring the leading tip nearer it. A steer begins before the mouth (``probe_clearance``), so the
        first steered moves only carry the tip up to the arm, and the one that turns it in
        gets nearer too (explored report set, session 31: widths 2051 gave its up arm up on
        the move whose tail had just entered it)."""
        rows = self.steps[self.target_since:] + [{"steer": move.steer, "tip_gap": gap}]
        vain, before = 0, None
        for r in rows:
            g = r.get("tip_gap")
            if r["steer"] != "straight" and (g is None or (before is not None and g >= before - 1e-9)):
                vain += 1
            before = g
        return vain

    def _landmark_at_tip(self, direction: str, view) -> str:
        """A confirmed stall: 'dead' at a terminal of the most probable map ``view``, else 'blocked'."""
        body = self.body_local()
        tip = body[-1] if direction == "f" else body[0]
        world = transform_points(view.map.node_pose(self.last.node), tip)[0]
        kind = "dead" if within(terminals(view), world, self.ecfg.explained) else "blocked"
        self.landmarks.append(Landmark(kind, int(self.last.node), (float(tip[0]), float(tip[1]))))
        log.info("explore: %s at (%.2f, %.2f) after a stall (%s)", kind, world[0], world[1], direction)
        return kind

    def _record(self, choice: Choice, move: Move, felt: Felt, event, views, gap: float) -> dict:
        rec = {"step": len(self.steps), "target": [round(float(v), 3) for v in choice.frontier.xy],
               "target_weight": round(choice.frontier.weight, 4), "target_cost": round(choice.cost, 3),
               "target_kind": choice.frontier.kind,
               "plan": choice.plan.kind, "action": move.direction, "steer": move.steer,
               "backoff": move.direction != choice.plan.move.direction,
               "status": felt.status, "nodes": len(self.nodes), "tip_gap": round(gap, 3),
               "live_hypotheses": sum(1 for v in views if v.share > 0.0),
               "frontiers": len(self.open_frontiers(views))}
        if event:
            rec["event"] = event
        self.steps.append(rec)
        return rec
