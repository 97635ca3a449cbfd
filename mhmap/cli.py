"""The ``mhmap`` command. The one module of ``mhmap`` allowed to reach the body (``sim``):
subcommands that need the simulator import their implementation lazily from ``sim``.

Every subcommand is implemented by a ``run(args) -> int`` function elsewhere; this file only
declares arguments and dispatches, and turns expected errors — every :class:`MhmapError`, and a
missing file — into one clear line (exit 2).
"""
from __future__ import annotations

import argparse
import importlib
import logging
import sys

from mhmap.config_io import add_config_arguments
from mhmap.errors import MhmapError

# subcommand -> "module:function"
COMMANDS = {
    "config": "mhmap.commands.config:run",
    "worlds": "sim.commands.worlds:run_worlds",
    "check-world": "sim.commands.worlds:run_check_world",
    "explore": "sim.commands.explore:run",
    "navigate": "sim.commands.navigate:run",
    "bench": "sim.commands.bench:run",
    "walk": "sim.commands.walk:run",
    "sense": "sim.commands.sense:run",
    "synth": "sim.commands.synth:run",
    "replay": "mhmap.commands.replay:run",
    "evaluate": "sim.commands.evaluate:run",
}


def _add_world(p, required=True):
    p.add_argument("--world", required=required, help="built-in world name or path to a world JSON file")


def _add_filter(p):
    """The configuration options of a command that maps."""
    add_config_arguments(p)
    p.add_argument("--particles", type=int, default=None, help="shorthand for --set filter.n_particles=N")
    p.add_argument("--n-jobs", type=int, default=None, help="shorthand for --set filter.n_jobs=N")


# mhmap.mappers.MAPPER_KINDS, pf first (the default); a literal so that the CLI starts without
# loading the mappers (tests/test_pipeline.py checks they agree)
MAPPER_NAMES = ["pf", "junction", "axis", "naive"]


def _config_command(sub) -> None:
    p = sub.add_parser("config", help="print the configuration tree as TOML (defaults, or a file with overrides)")
    add_config_arguments(p)


def _worlds_command(sub) -> None:
    p = sub.add_parser("worlds", help="list the built-in worlds")
    p.add_argument("--json", action="store_true", help="machine-readable output")


def _check_world_command(sub) -> None:
    p = sub.add_parser("check-world", help="validate a world file or built-in world and print its summary")
    p.add_argument("world", metavar="PATH_OR_NAME")
    p.add_argument("--json", action="store_true")


def _explore_command(sub) -> None:
    p = sub.add_parser("explore", help="the robot explores a world on its own; writes a run directory")
    _add_world(p)
    p.add_argument("--body", choices=["kinematic", "bullet"], default="kinematic",
                   help="kinematic: the command-driven synthetic body (fast); bullet: the pybullet snake")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="run directory to write")
    p.add_argument("--max-steps", type=int, default=None, help="budget: concertina steps (moves)")
    p.add_argument("--max-minutes", type=float, default=None, help="budget: wall minutes of this invocation")
    p.add_argument("--mapper", choices=["pf", "junction"], default="pf")
    _add_filter(p)
    p.add_argument("--joint-noise", type=float, default=None, help="kinematic body: σ of joint-angle noise [rad]")
    p.add_argument("--motion-noise-scale", type=float, default=None, help="kinematic body: motion-noise multiplier")
    p.add_argument("--hold", type=float, default=None, metavar="SECONDS",
                   help="instead: the Bullet robot holds its start posture this many simulated seconds")
    p.add_argument("--gui", action="store_true", help="open the pybullet GUI (with --hold)")


def _navigate_command(sub) -> None:
    p = sub.add_parser("navigate", help="drive an explored robot to a place on its map")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a finished `mhmap explore` run directory")
    p.add_argument("--to", nargs=2, type=float, metavar=("X", "Y"), help="target in the map (world) frame [m]")
    p.add_argument("--to-terminal", type=int, default=None, metavar="ID",
                   help="target: terminal ID of the map's terminal list (printed by --list-terminals)")
    p.add_argument("--list-terminals", action="store_true", help="print the map's terminals and exit")
    p.add_argument("--max-steps", type=int, default=60)
    p.add_argument("--out", help="navigation run directory to write")


def _bench_command(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks that print ratios measured in one run")
    p.add_argument("what", choices=["sim", "sensing", "kernels", "icp", "filter", "gait", "growth"])
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--quick", action="store_true", help="smaller sizes (for tests)")
    p.add_argument("--particles", type=int, default=None, help="growth: particles of the pf mapper (default 40)")
    p.add_argument("--out", default=None, help="growth: directory for the run and growth.png (default: a temporary one)")
    p.add_argument("--repeats", type=int, default=None,
                   help="growth: replays of the two compared blocks, interleaved (default 5; 2 with --quick; 0: none)")


def _walk_command(sub) -> None:
    p = sub.add_parser("walk", help="K concertina gait steps in Bullet (chapter 5)")
    _add_world(p)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--backward", action="store_true")
    p.add_argument("--return", dest="return_trip", action="store_true",
                   help="after the K steps, K steps the other way (back towards the start)")
    p.add_argument("--sweep", action="store_true", help="front and back sweep after each step")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    add_config_arguments(p)


def _sense_command(sub) -> None:
    p = sub.add_parser("sense", help="sweep along a route and write spatial curves (chapter 2)")
    _add_world(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument("--source", choices=["synthetic", "bullet"], default="synthetic")
    p.add_argument("--steps", type=int, default=3, help="gait steps with sweeps (bullet source)")
    p.add_argument("--no-pictures", action="store_true")


def _synth_command(sub) -> None:
    p = sub.add_parser("synth", help="map a synthetic experience along a route visiting every arm")
    _add_world(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument("--mapper", choices=MAPPER_NAMES, default="pf")
    _add_filter(p)
    p.add_argument("--joint-noise", type=float, default=None, help="σ of joint-angle noise [rad]")
    p.add_argument("--motion-noise-scale", type=float, default=None, help="multiplier of the motion-estimate noise")


def _replay_command(sub) -> None:
    p = sub.add_parser("replay", help="map a recorded experience offline")
    p.add_argument("experience", metavar="EXPERIENCE_OR_RUN_DIR")
    p.add_argument("--out", required=True)
    p.add_argument("--mapper", choices=MAPPER_NAMES, default="pf")
    _add_filter(p)


def _evaluate_command(sub) -> None:
    p = sub.add_parser("evaluate", help="score a run directory against a world's ground truth")
    p.add_argument("run_dir", metavar="RUN_DIR")
    _add_world(p)
    p.add_argument("--json", action="store_true")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="mhmap", description="Proprioceptive multi-hypothesis mapping of pipe networks with a snake robot.")
    ap.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-v info, -vv debug)")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    _config_command(sub)
    _worlds_command(sub)
    _check_world_command(sub)
    _explore_command(sub)
    _navigate_command(sub)
    _bench_command(sub)
    _walk_command(sub)
    _sense_command(sub)
    _synth_command(sub)
    _replay_command(sub)
    _evaluate_command(sub)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    logging.basicConfig(level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
                        format="%(levelname)s %(name)s: %(message)s")
    if not args.command:
        ap.print_help()
        return 0
    modname, fname = COMMANDS[args.command].split(":")
    try:
        mod = importlib.import_module(modname)
    except ModuleNotFoundError as exc:
        print(f"mhmap {args.command}: not available in this build ({exc})", file=sys.stderr)
        return 3
    fn = getattr(mod, fname)
    try:
        return int(fn(args) or 0)
    except (MhmapError, FileNotFoundError) as exc:
        print(f"mhmap {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mhmap {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
