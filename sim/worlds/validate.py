"""Parsing and validation of world files (DESIGN.md "World files").

Refuses, with a message naming the file, the problem and where: text that is not JSON, a
document that is not an object, missing keys, non-numeric or non-finite numbers (NaN and
Infinity are accepted by Python's json and refused here), walls with fewer than 2 points,
walls that enclose no region, a start outside the free space, a straight robot that does not
fit at its start, and a pipe narrower than the robot. Nothing is half-built: a ``World`` is
returned only when every check passed.
"""
from __future__ import annotations

import json
import math
from numbers import Real
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import polygonize, unary_union
from shapely import affinity

from mhmap.config import RobotConfig
from .model import World, WorldError

REQUIRED = ("name", "pipe_width", "start", "walls")
ENDPOINT_TOL = 1e-6


def _num(value: Any, where: str, src: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise WorldError(f"{src}: {where} must be a number, got {json.dumps(value)[:40]}")
    v = float(value)
    if not math.isfinite(v):
        raise WorldError(f"{src}: {where} is not finite ({value})")
    return v


def parse_world_text(text: str, src: str) -> dict:
    try:
        data = json.loads(text, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise WorldError(f"{src}: not JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    if not isinstance(data, dict):
        raise WorldError(f"{src}: a world must be a JSON object, got {type(data).__name__}")
    return data


def load_world_file(path) -> World:
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise WorldError(f"{path}: no such world file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldError(f"{path}: cannot read ({exc})") from None
    return world_from_dict(parse_world_text(text, str(path)), str(path))


def world_from_dict(data: dict, src: str = "<dict>", robot: RobotConfig = RobotConfig()) -> World:
    if not isinstance(data, dict):
        raise WorldError(f"{src}: a world must be a JSON object, got {type(data).__name__}")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise WorldError(f"{src}: missing key{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise WorldError(f"{src}: 'name' must be a non-empty string")
    width = _num(data["pipe_width"], "'pipe_width'", src)
    if width <= 0:
        raise WorldError(f"{src}: 'pipe_width' must be positive, got {width}")
    st = data["start"]
    if not isinstance(st, dict):
        raise WorldError(f"{src}: 'start' must be an object with x, y, theta")
    for k in ("x", "y", "theta"):
        if k not in st:
            raise WorldError(f"{src}: missing key start.{k}")
    start = np.array([_num(st[k], f"start.{k}", src) for k in ("x", "y", "theta")])
    walls_raw = data["walls"]
    if not isinstance(walls_raw, list) or not walls_raw:
        raise WorldError(f"{src}: 'walls' must be a non-empty list of polylines")
    walls = []
    for i, w in enumerate(walls_raw):
        if not isinstance(w, list):
            raise WorldError(f"{src}: walls[{i}] must be a list of [x, y] points")
        if len(w) < 2:
            raise WorldError(f"{src}: walls[{i}] has {len(w)} point{'s' if len(w) != 1 else ''}; a wall needs at least 2")
        pts = []
        for j, p in enumerate(w):
            if not isinstance(p, list) or len(p) != 2:
                raise WorldError(f"{src}: walls[{i}][{j}] must be a point [x, y], got {json.dumps(p)[:40]}")
            pts.append([_num(p[0], f"walls[{i}][{j}][0]", src), _num(p[1], f"walls[{i}][{j}][1]", src)])
        arr = np.array(pts)
        if np.all(np.linalg.norm(arr - arr[0], axis=1) < ENDPOINT_TOL):
            raise WorldError(f"{src}: walls[{i}] has all its points at ({arr[0,0]:g}, {arr[0,1]:g}); it is no wall")
        walls.append(arr)
    walls = _close_lone_polylines(walls)
    free = _free_region(walls, start, src)
    _check_robot_fits(free, start, width, robot, src)
    extra = {k: v for k, v in data.items() if k not in REQUIRED}
    return World(name=name, pipe_width=width, start=start, walls=walls, free_space=free, source=src, extra=extra)


def _close_lone_polylines(walls: list) -> list:
    """A polyline whose two ends touch no other wall is closed from its last point to its first."""
    lines = [LineString(w) for w in walls]
    out = []
    for i, w in enumerate(walls):
        if len(w) >= 3 and np.linalg.norm(w[0] - w[-1]) > ENDPOINT_TOL:
            others = unary_union([l for k, l in enumerate(lines) if k != i]) if len(lines) > 1 else None
            dangling = all(others is None or others.distance(Point(p)) > ENDPOINT_TOL for p in (w[0], w[-1]))
            if dangling:
                w = np.vstack([w, w[:1]])
        out.append(w)
    return out


def _free_region(walls: list, start: np.ndarray, src: str) -> Polygon:
    noded = unary_union([LineString(w) for w in walls])
    faces = list(polygonize(noded))
    if not faces:
        raise WorldError(f"{src}: the walls enclose no region (walls must join into a closed boundary)")
    p = Point(start[0], start[1])
    inside = [f for f in faces if f.contains(p)]
    if not inside:
        # with nested faces (islands) the smallest containing face is the free one; none contains the start
        raise WorldError(f"{src}: start ({start[0]:g}, {start[1]:g}) is outside the free space enclosed by the walls")
    free = min(inside, key=lambda f: f.area)
    return free


def _check_robot_fits(free: Polygon, start: np.ndarray, width: float, robot: RobotConfig, src: str) -> None:
    w = robot.seg_width
    if width <= w:
        raise WorldError(f"{src}: pipe_width {width:g} m is not wider than the robot ({w:g} m)")
    eroded = free.buffer(-w / 2.0)
    if eroded.is_empty:
        raise WorldError(f"{src}: the pipe is narrower than the robot ({w:g} m) everywhere")
    body_len = robot.n_segments * robot.seg_length
    body = box(-body_len / 2.0, -w / 2.0, body_len / 2.0, w / 2.0)
    body = affinity.rotate(body, start[2], origin=(0, 0), use_radians=True)
    body = affinity.translate(body, start[0], start[1])
    if not free.buffer(1e-6).contains(body):
        outside = body.difference(free)
        c = outside.centroid
        raise WorldError(f"{src}: the straight robot ({body_len:g} m x {w:g} m) does not fit at its start pose: "
                         f"it crosses a wall near ({c.x:.2f}, {c.y:.2f})")
    pieces = [eroded] if eroded.geom_type == "Polygon" else list(eroded.geoms)
    if len(pieces) > 1:
        home = [g for g in pieces if g.distance(Point(start[0], start[1])) < 1e-6]
        home = home[0] if home else pieces[0]
        others = [g for g in pieces if g is not home]
        near = min(others, key=lambda g: g.distance(home))
        a, b = _nearest(home, near)
        raise WorldError(f"{src}: the pipe is narrower than the robot ({w:g} m) near "
                         f"({(a[0]+b[0])/2:.2f}, {(a[1]+b[1])/2:.2f}); part of the network is unreachable")


def _nearest(g1, g2):
    from shapely.ops import nearest_points
    p, q = nearest_points(g1, g2)
    return (p.x, p.y), (q.x, q.y)
