"""``mhmap synth --world W --seed N --out DIR [--mapper ...]``: map a synthetic experience along a
route that visits every arm (the job: :func:`sim.synth_job.synth`)."""
from __future__ import annotations

from mhmap.config_io import config_from_args
from sim.synth_job import synth


def run(args) -> int:
    m = synth(args.world, args.seed, args.out, args.mapper, config_from_args(args), args.joint_noise,
              args.motion_noise_scale)
    print(f"{args.world} seed {args.seed}: {args.mapper} map with {len(m['skeletons'])} skeletons, "
          f"{len(m['junctions'])} junctions -> {args.out}")
    return 0
