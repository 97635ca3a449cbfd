"""The experience: everything the brain sensed and did, enough to replay the mapper offline.

One ``NodeRecord`` per map node (one sweep = one posture image). Producers: the Bullet harness
(``sim``), the synthetic source (``sim.synthetic``) and, one day, a real robot. Consumers: sensing
and mapping. Ground truth may ride along (``truth_*`` fields) for evaluation only; the brain's
code never reads those fields.

Frames: the *node frame* is the body frame (segment N/2, see ``mhmap.geometry.kinematics``) of
the rest posture at the start of the sweep. ``snapshot_poses[s]`` is the brain's estimate (from
its reference poses, section 4.3.2 / 2.5.2) of the body-frame segment pose at snapshot s, in
the node frame. ``motion`` is the brain's motion estimate (section 4.4.3): the pose of this
node's GPAC frame in the previous node's GPAC frame (zeros for the first node).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from ..errors import MhmapError

SWEEPS = ("front", "back")
ACTIONS = ("f", "b", "0")


class ExperienceError(MhmapError, ValueError):
    pass


@dataclass
class NodeRecord:
    node: int
    sweep: str                       # the half swept: "front" (the head's) | "back" (the tail's)
    action: str                      # "f" | "b" | "0" : the gait action that preceded this node
    rest_phi: np.ndarray             # (n_joints,) rest posture joint angles
    snapshots: np.ndarray            # (S, n_joints) joint angles at the end of each sweep transition
    snapshot_poses: np.ndarray       # (S, 3) body-frame pose at each snapshot, in the node frame
    motion: np.ndarray               # (3,) GPAC-frame motion estimate from the previous node
    truth_body_pose: np.ndarray | None = None   # harness only: true body-frame pose in the world
    truth_gpac_pose: np.ndarray | None = None   # harness only: true GPAC-frame pose in the world
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        where = f"node {self.node}"
        if self.sweep not in SWEEPS:
            raise ExperienceError(f"{where}: sweep must be one of {SWEEPS}, got {self.sweep!r}")
        if self.action not in ACTIONS:
            raise ExperienceError(f"{where}: action must be one of {ACTIONS}, got {self.action!r}")
        self.rest_phi = np.asarray(self.rest_phi, float).reshape(-1)
        self.snapshots = np.asarray(self.snapshots, float).reshape(-1, self.rest_phi.size)
        self.snapshot_poses = np.asarray(self.snapshot_poses, float).reshape(-1, 3)
        self.motion = np.asarray(self.motion, float).reshape(3)
        if len(self.snapshots) != len(self.snapshot_poses):
            raise ExperienceError(f"{where}: {len(self.snapshots)} snapshots but {len(self.snapshot_poses)} snapshot poses")
        for name in ("rest_phi", "snapshots", "snapshot_poses", "motion"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ExperienceError(f"{where}: {name} contains non-finite values")


@dataclass
class Experience:
    nodes: list[NodeRecord]
    meta: dict[str, Any] = field(default_factory=dict)   # world name, start pose, robot config, seed, source

    def __len__(self) -> int:
        return len(self.nodes)

    def save(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        counts = np.array([len(n.snapshots) for n in self.nodes], int)
        nj = self.nodes[0].rest_phi.size if self.nodes else 0

        def stack(name, shape):
            vals = [getattr(n, name) for n in self.nodes]
            if any(v is None for v in vals):
                return None
            return np.array(vals, float).reshape(shape)

        arrays = dict(
            node=np.array([n.node for n in self.nodes], int),
            sweep=np.array([n.sweep for n in self.nodes], dtype="U5"),
            action=np.array([n.action for n in self.nodes], dtype="U1"),
            rest_phi=np.array([n.rest_phi for n in self.nodes], float).reshape(-1, nj),
            snapshot_count=counts,
            snapshots=(np.concatenate([n.snapshots for n in self.nodes]) if self.nodes else np.zeros((0, nj))),
            snapshot_poses=(np.concatenate([n.snapshot_poses for n in self.nodes]) if self.nodes else np.zeros((0, 3))),
            motion=np.array([n.motion for n in self.nodes], float).reshape(-1, 3),
            meta=np.array(json.dumps(self.meta, default=_json_default)),
            extra=np.array(json.dumps([n.extra for n in self.nodes], default=_json_default)),
        )
        for name in ("truth_body_pose", "truth_gpac_pose"):
            v = stack(name, (-1, 3))
            if v is not None:
                arrays[name] = v
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(tmp, **arrays)
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path) -> "Experience":
        path = Path(path)
        if path.is_dir():
            path = path / "experience.npz"
        if not path.exists():
            raise ExperienceError(f"{path}: no such experience file")
        try:
            z = np.load(path, allow_pickle=False)
        except Exception as exc:  # zipfile / format errors
            raise ExperienceError(f"{path}: not a readable experience .npz ({exc})") from None
        required = ("node", "sweep", "action", "rest_phi", "snapshot_count", "snapshots", "snapshot_poses", "motion")
        missing = [k for k in required if k not in z.files]
        if missing:
            raise ExperienceError(f"{path}: missing arrays {missing}")
        z = {k: z[k] for k in z.files}         # decompress every array once, not once per node
        files = set(z)
        counts = z["snapshot_count"]
        if counts.sum() != len(z["snapshots"]):
            raise ExperienceError(f"{path}: snapshot_count sums to {counts.sum()} but {len(z['snapshots'])} snapshots stored")
        starts = np.concatenate([[0], np.cumsum(counts)])
        extra = json.loads(str(z["extra"])) if "extra" in files else [{}] * len(counts)
        nodes = []
        for i in range(len(counts)):
            a, b = starts[i], starts[i + 1]
            nodes.append(NodeRecord(
                node=int(z["node"][i]), sweep=str(z["sweep"][i]), action=str(z["action"][i]),
                rest_phi=z["rest_phi"][i], snapshots=z["snapshots"][a:b], snapshot_poses=z["snapshot_poses"][a:b],
                motion=z["motion"][i],
                truth_body_pose=z["truth_body_pose"][i] if "truth_body_pose" in files else None,
                truth_gpac_pose=z["truth_gpac_pose"][i] if "truth_gpac_pose" in files else None,
                extra=extra[i] if i < len(extra) else {},
            ))
        meta = json.loads(str(z["meta"])) if "meta" in files else {}
        return cls(nodes=nodes, meta=meta)


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serializable: {type(o).__name__}")
