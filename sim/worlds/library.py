"""Built-in worlds, loadable by name: ``straight``, the six worlds of the original study and
``dead_end`` (an 8 m straight pipe whose far end is 1.8 m ahead of the head: the short exploration)."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from .model import World, WorldError
from .validate import load_world_file, parse_world_text, world_from_dict

BUILTIN_WORLDS = ("straight", "T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction",
                  "L_left_junction", "60_left_junction", "dead_end")


def builtin_world(name: str) -> World:
    if name not in BUILTIN_WORLDS:
        raise WorldError(f"unknown built-in world {name!r}; built-ins: {', '.join(BUILTIN_WORLDS)}")
    res = resources.files("sim.worlds") / "data" / f"{name}.json"
    return world_from_dict(parse_world_text(res.read_text(), f"builtin:{name}"), f"builtin:{name}")


def load_world(name_or_path) -> World:
    """A world by built-in name, or from a JSON file in the DESIGN.md format."""
    if isinstance(name_or_path, World):
        return name_or_path
    s = str(name_or_path)
    if s in BUILTIN_WORLDS:
        return builtin_world(s)
    p = Path(s)
    if p.suffix.lower() == ".json" or p.exists() or "/" in s:
        return load_world_file(p)
    raise WorldError(f"{s}: neither a built-in world ({', '.join(BUILTIN_WORLDS)}) nor an existing file")
