"""Worlds: the DESIGN.md world format, its validation, the built-in library and a parametric builder."""
from .model import World, WorldError
from .validate import load_world_file, world_from_dict
from .library import BUILTIN_WORLDS, builtin_world, load_world

__all__ = ["World", "WorldError", "load_world", "load_world_file", "world_from_dict", "BUILTIN_WORLDS", "builtin_world"]
