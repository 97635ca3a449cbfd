"""Parametric worlds for experiments: straight pipes, bends, junctions, smooth random curves.

Each builder lays out pipe centrelines, takes the union of the pipes (shapely buffers with
flat caps and mitred joins), and emits the boundary as wall polylines in the DESIGN.md format;
the result is validated like any file (``world_from_dict``).
"""
from __future__ import annotations

import math

import numpy as np
from shapely.geometry import LineString
from shapely.ops import unary_union

from .model import World, WorldError
from .validate import world_from_dict

DEFAULT_START = (-1.8, 0.0, 0.0)


def _pipe(points, width: float):
    return LineString(points).buffer(width / 2.0, cap_style="flat", join_style="mitre", mitre_limit=10.0)


def world_from_pipes(name: str, centrelines: list, width: float, start=DEFAULT_START, **extra) -> World:
    """A world whose free space is the union of pipes of ``width`` along the given centrelines."""
    if width <= 0:
        raise WorldError(f"builder {name}: pipe width must be positive, got {width}")
    region = unary_union([_pipe(c, width) for c in centrelines])
    if region.geom_type != "Polygon":
        raise WorldError(f"builder {name}: pipes do not form one connected region")
    region = region.simplify(1e-6)
    walls = [np.asarray(region.exterior.coords)[:-1].round(6).tolist()]
    walls += [np.asarray(r.coords)[:-1].round(6).tolist() for r in region.interiors]
    d = {"name": name, "pipe_width": width,
         "start": {"x": float(start[0]), "y": float(start[1]), "theta": float(start[2])},
         "walls": walls, **extra}
    return world_from_dict(d, src=f"builder:{name}")


def straight_pipe(length: float = 16.0, width: float = 0.4, back: float = 5.0, name: str | None = None) -> World:
    """A straight pipe along +x from x = -back to x = length - back, dead ends at both ends."""
    return world_from_pipes(name or f"straight_{length:g}x{width:g}", [[(-back, 0.0), (length - back, 0.0)]], width,
                            generator="straight_pipe", params={"length": length, "width": width})


def _arm(origin, angle: float, length: float):
    return [tuple(origin), (origin[0] + length * math.cos(angle), origin[1] + length * math.sin(angle))]


def bend(angle_deg: float = 90.0, width: float = 0.4, lead: float = 4.2, arm: float = 5.0, name: str | None = None) -> World:
    """A pipe from x = -5 running +x for ``lead`` past the start region, then turning left by ``angle_deg``."""
    corner = (lead, 0.0)
    a = math.radians(angle_deg)
    end = (corner[0] + arm * math.cos(a), corner[1] + arm * math.sin(a))
    return world_from_pipes(name or f"bend_{angle_deg:g}", [[(-5.0, 0.0), corner, end]], width,
                            generator="bend", params={"angle_deg": angle_deg, "width": width, "lead": lead, "arm": arm})


def junction(kind: str = "T_side", angle_deg: float = 90.0, width: float = 0.4, lead: float = 4.2,
             arm: float = 5.0, name: str | None = None) -> World:
    """Junction worlds: ``T_side`` (straight through, one side arm at ``angle_deg``), ``T_bottom``
    (the pipe splits left and right), ``Y`` (two arms at ±``angle_deg``/2), ``X`` (a cross)."""
    c = (lead, 0.0)
    a = math.radians(angle_deg)
    main = [(-5.0, 0.0), c]
    if kind == "T_side":
        lines = [main + [(c[0] + arm, 0.0)], _arm(c, a, arm)]
    elif kind == "T_bottom":
        lines = [main, _arm(c, a, arm), _arm(c, -a, arm)]
    elif kind == "Y":
        lines = [main, _arm(c, a / 2, arm), _arm(c, -a / 2, arm)]
    elif kind == "X":
        lines = [main + [(c[0] + arm, 0.0)], _arm(c, a, arm), _arm(c, -a, arm)]
    else:
        raise WorldError(f"builder: unknown junction kind {kind!r} (T_side, T_bottom, Y, X)")
    return world_from_pipes(name or f"{kind}_{angle_deg:g}", lines, width, generator="junction",
                            params={"kind": kind, "angle_deg": angle_deg, "width": width, "lead": lead, "arm": arm})


def curved_pipe(seed: int = 0, length: float = 16.0, width: float = 0.4, max_curvature: float = 0.35,
                name: str | None = None) -> World:
    """A smooth random curved pipe: the centreline's curvature is a seeded sum of low-frequency
    sinusoids, bounded by ``max_curvature`` [1/m]; the first 7 m are straight so the robot fits."""
    rng = np.random.default_rng(seed)
    ds = 0.05
    s = np.arange(0.0, length, ds)
    k = np.zeros_like(s)
    for _ in range(3):
        k += rng.uniform(-1, 1) * np.sin(2 * np.pi * s / rng.uniform(3.0, 8.0) + rng.uniform(0, 2 * np.pi))
    k *= max_curvature / max(np.abs(k).max(), 1e-9)
    k[s < 7.0] = 0.0
    ramp = (s >= 7.0) & (s < 8.0)
    k[ramp] *= (s[ramp] - 7.0)
    heading = np.cumsum(k) * ds
    xy = np.column_stack([np.cumsum(np.cos(heading)) * ds, np.cumsum(np.sin(heading)) * ds]) - np.array([5.0, 0.0])
    pts = xy[::4]
    region = LineString(pts).buffer(width / 2.0, cap_style="flat", join_style="round", quad_segs=4)
    if not region.is_valid or region.geom_type != "Polygon" or len(region.interiors):
        raise WorldError(f"builder curved_pipe(seed={seed}): the pipe crosses itself; lower max_curvature")
    return world_from_pipes(name or f"curved_{seed}", [pts], width, generator="curved_pipe",
                            params={"seed": seed, "length": length, "width": width, "max_curvature": max_curvature})

