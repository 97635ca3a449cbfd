"""The root control loop (section 5.6): every 10 ms read φ, step the behaviour, write the merged
commands to the probe, update stability (5.10) and the reference poses (Algorithm 3).

The driver keeps the last command so a NULL output persists with the previous value. Every
``run`` has a tick bound: a behaviour that does not finish in time ends with status "stalled".
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..config import RobotConfig, StabilityConfig
from ..motion.reference import ReferencePoses
from .behaviour import Behaviour
from ..config.gait import GaitConfig
from .stability import StabilityMonitor, segment_prescriptive_stable


class Driver:
    def __init__(self, probe, robot: RobotConfig = RobotConfig(), gait: GaitConfig = GaitConfig(),
                 stability: StabilityConfig = StabilityConfig()):
        self.probe = probe
        self.robot = robot
        self.gait = gait
        self.n = int(probe.n_joints)
        if self.n != robot.n_joints:
            raise ValueError(f"probe has {self.n} joints but the robot config has {robot.n_joints}")
        self.phi = np.asarray(probe.read_angles(), float)
        self.alpha = self.phi.copy()
        self.torque = np.full(self.n, gait.torque.high)
        self.bits = np.zeros(self.n, bool)
        self.stab = StabilityMonitor(self.n, stability, robot.tick)
        self.stab.prime(self.phi)
        # stricter window for reference creation/deactivation (SettleConfig.ref_var_threshold)
        self.ref_stab = StabilityMonitor(self.n, replace(stability, var_threshold=gait.settle.ref_var_threshold), robot.tick)
        self.ref_stab.prime(self.phi)
        self.refs = ReferencePoses(robot.n_segments, robot.seg_length, robot.body_index)
        self.refs.initialize(self.phi)
        self.ticks = 0
        self.listeners = []
        # (forward, joint angles): the wall-given front shape a shape-following Front-Extend uses
        self.front_shape = None
        # callables (stage_name, status) run after each gait stage (control.step._run_stage)
        self.stage_listeners = []

    def tick(self, behaviour: Behaviour):
        phi = np.asarray(self.probe.read_angles(), float)
        self.phi = phi
        self.stab.update(phi)
        self.ref_stab.update(phi)
        out = behaviour.step(phi)
        self.alpha = np.where(np.isnan(out.alpha), self.alpha, out.alpha)
        self.torque = np.where(np.isnan(out.torque), self.torque, out.torque)
        self.bits = out.bits.copy()
        self.refs.update(phi, segment_prescriptive_stable(out.bits), self.ref_stab.segment_local_stable())
        self.probe.set_targets(self.alpha, self.torque)
        self.probe.step(1)
        self.ticks += 1
        for cb in self.listeners:
            cb(self, phi, out)
        return out

    def run(self, behaviour: Behaviour, max_ticks: int) -> str:
        for _ in range(int(max_ticks)):
            self.tick(behaviour)
            if behaviour.done:
                return behaviour.status
        return "stalled"

    def body_estimate(self) -> np.ndarray | None:
        """The brain's body-frame pose from the reference poses (section 2.5.1)."""
        return self.refs.estimate(self.phi)
