import cProfile, pstats, numpy as np, time
from sim.bench.growth import network
from sim.synthetic import SyntheticSource
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mappers import make_mapper
from mhmap.pipeline import start_pose
world, _ = network()
exp = SyntheticSource(world, seed=0).run("explore")
cfg = MhmapConfig(); sen = SpatialSensor(cfg)
m = make_mapper("pf", cfg, np.random.default_rng(0)); m.set_origin(start_pose(exp))
sensed = [sen.process(r) for r in exp.nodes]
pe, pl = cProfile.Profile(), cProfile.Profile()
for i, (r, s) in enumerate(zip(exp.nodes, sensed)):
    p = pe if 30 <= i < 90 else pl if i >= len(exp.nodes) - 60 else None
    if p: p.enable()
    m.add_node(r, s)
    if p: p.disable()
for name, p in (("nodes 30-89", pe), ("last 60", pl)):
    print("=====", name)
    pstats.Stats(p).sort_stats("cumulative").print_stats(28)
