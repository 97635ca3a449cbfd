"""The navigation job: from an exploration's final state to a place on its map.

``navigate_run(run_dir, out, target=(x, y))`` loads ``explore_state.pkl`` of a finished
``mhmap explore`` run (the explorer with its mapper and landmarks, and the body's state), drives
the :class:`mhmap.explore.navigator.Navigator` there, and writes a run directory of its own:
``trajectory.csv`` of the navigation's nodes (ending at the arrival), ``map.json`` (the map as
updated on the way), ``experience.npz``, ``run.json`` (target, exit reason, the believed and the
true arrival error of the leading tip — the truth from the harness, for the record only) and
``map_over_walls.png``. Navigation needs a body whose state can be restored: the kinematic body
(the Bullet body replays its moves first, which costs the exploration's physics again).
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from mhmap.errors import UserError
from mhmap.explore.frontier import hypotheses, terminals
from mhmap.explore.navigator import Navigator
from mhmap.io.experience import Experience
from mhmap.io.run_dir import RunDir, trajectory_rows
from mhmap.sensing.pipeline import SpatialSensor

from .exploration import FINAL_STATE, load_state, make_body

log = logging.getLogger(__name__)


def _final_state(run_dir: Path) -> dict:
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UserError(f"{run_dir}: no such run directory")
    st = load_state(run_dir / FINAL_STATE)
    if st is None:
        raise UserError(f"{run_dir}: no finished exploration state ({FINAL_STATE}); run `mhmap explore` to the end first")
    return st


def _job(run_dir: Path) -> dict:
    import json
    info = json.loads((Path(run_dir) / "run.json").read_text())
    return info


def map_terminals(run_dir) -> list[tuple[float, float]]:
    """The terminals of the exploration's most probable map (``--to-terminal`` ids)."""
    return _terminals(_final_state(Path(run_dir))["explorer"])


def _terminals(ex) -> list[tuple[float, float]]:
    return [tuple(float(v) for v in t) for t in terminals(hypotheses(ex.mapper)[0])]


def _target(ex, target, terminal, max_steps) -> np.ndarray:
    """The checked target point of a trip (from ``--to`` or ``--to-terminal``)."""
    if (target is None) == (terminal is None):
        raise UserError("navigate: give exactly one of --to X Y or --to-terminal ID")
    if terminal is not None:
        terms = _terminals(ex)
        if not 0 <= terminal < len(terms):
            raise UserError(f"navigate: --to-terminal {terminal}: the map has terminals 0..{len(terms) - 1}")
        target = terms[terminal]
    target = np.asarray(target, float).reshape(-1)
    if target.shape != (2,) or not np.all(np.isfinite(target)):
        raise UserError(f"navigate: the target must be two finite numbers, got {target.tolist()}")
    if max_steps < 1:
        raise UserError(f"navigate: --max-steps must be >= 1, got {max_steps}")
    return target


def navigate_run(run_dir, out, target=None, terminal: int | None = None, max_steps: int = 60,
                 progress: bool = True) -> dict:
    from .worlds import load_world
    run_dir = Path(run_dir)
    st = _final_state(run_dir)
    info = _job(run_dir)
    ex = st["explorer"]
    target = _target(ex, target, terminal, max_steps)
    cfgd = info["config"]
    world = load_world(info["world"])
    body = make_body(cfgd["body"], world, int(info["seed"]), ex.cfg, cfgd.get("joint_noise") or 0.0,
                     cfgd.get("motion_noise_scale") or 1.0)
    ex.attach(body, SpatialSensor(ex.cfg))
    body.restore(st["body"])
    rd = RunDir(out, "navigate", world.name, info["seed"], {"from": str(run_dir), "target": target.tolist(),
                                                            "max_steps": max_steps, "mhmap": cfgd.get("mhmap")})
    nav = Navigator(ex, target)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=max_steps, desc="navigate", unit="move", leave=False)
    try:
        nav.run(max_steps, on_step=(lambda n, r: bar.update(1)) if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
        if hasattr(body, "close"):
            body.close()
    return _write(rd, nav, body, world, run_dir)


def _write(rd: RunDir, nav: Navigator, body, world, run_dir: Path) -> dict:
    """The navigation's run directory: trajectory of its own nodes, map, experience, run.json
    with the believed and the true arrival error, picture."""
    ex, target = nav.ex, nav.target
    believed = nav.believed_tip()
    tail, head = body.true_tips()
    true_tip = head if nav.lead == "f" else tail
    nodes = ex.nodes[nav.first_node:]
    rd.write_trajectory(trajectory_rows(nodes, ex.mapper.poses[nav.first_node:]))
    m = ex.mapper.to_map_dict()
    rd.write_map(m)
    if nodes:
        Experience(nodes, meta=dict(body.meta(), navigation_from=str(run_dir))).save(rd.file("experience.npz"))
    res = {"exit_reason": nav.exit_reason, "moves": len(nav.steps), "target": target.tolist(),
           "lead": "head" if nav.lead == "f" else "tail",
           "believed_tip": np.round(believed, 4).tolist(), "true_tip": np.round(true_tip, 4).tolist(),
           "believed_error": round(float(np.hypot(*(believed - target))), 4),
           "arrival_error": round(float(np.hypot(*(true_tip - target))), 4)}
    try:
        from .pictures import save_map_over_walls
        save_map_over_walls(rd.path, m, world, f"{world.name}: navigate to ({target[0]:.2f}, {target[1]:.2f}) — "
                                               f"{nav.exit_reason}, true tip error {res['arrival_error']:.2f} m")
    except Exception as exc:
        log.warning("navigation picture failed: %s", exc)
    rd.finish("done", nav.exit_reason, steps=nav.steps, navigation=res)
    return res
