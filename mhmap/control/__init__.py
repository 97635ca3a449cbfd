"""mhmap.control: the gait of chapter 5, driven tick by tick on a probe.

- ``params``: ``GaitConfig``, the gait's parameters by section (torque, settle, extend,
  recovery, anchor, sweep, slip).
- ``behaviour``: behaviours, smooth motion and merges (5.6-5.9); ``driver``: the root control
  loop (5.6); ``stability``: local/whole-body stability (5.10); ``fitting``: anchor curves (5.5).
- ``side``: direction-relative joint numbering (5.6); ``shape``: bends and corners from joint
  angles (5.9).
- the stages of a concertina step (5.11): ``stage`` (common machinery, Algorithm 5, Rest,
  Retract), ``front_extend`` (5.11.1), ``anchors`` (Front-Anchor, Back-Extend, Back-Anchor,
  5.11.2-4); ``recovery``: what an obstructed Front-Extend tries, in order; ``step``: one step as
  a sequence of stages; ``slip``: slip signs (4.2).
- ``sweep``: PokeWalls (5.13); ``backoff``: back off before a dead end; ``odometry``: step
  odometry from the anchors.
"""
