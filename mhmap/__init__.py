"""mhmap — the brain: proprioceptive mapping of confined pipe networks by a snake robot.

Everything under this package works from joint angles only (the probe interface of
``mhmap.probe``) or from recorded experiences; it never imports pybullet nor ``sim``
(the command-line entry point ``mhmap.cli`` aside).
"""
__version__ = "0.1.0"
