import sys, numpy as np, matplotlib; matplotlib.use("Agg"); import matplotlib.pyplot as plt
from mhmap.io.experience import Experience
from sim.generator import generate_world
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.geometry.poses import transform_points
run, gs, cls, out = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
nodes = [int(x) for x in sys.argv[5].split(",")]
w = generate_world(gs, cls); ex = Experience.load(f"{run}/experience.npz"); sen = SpatialSensor(MhmapConfig())
fig, ax = plt.subplots(figsize=(9, 9))
for wl in w.walls: wl = np.asarray(wl); ax.plot(wl[:, 0], wl[:, 1], "k-", lw=0.8)
for i, k in enumerate(nodes):
    rec = ex.nodes[k]; s = sen.process(rec); B = np.asarray(rec.truth_body_pose, float)
    col = plt.cm.viridis(i / max(1, len(nodes) - 1))
    from mhmap.mapping.node_geometry import node_geometry
    ng = node_geometry(rec, s); G = np.asarray(rec.truth_gpac_pose, float)
    p = transform_points(G, ng.curve); ax.plot(p[:, 0], p[:, 1], "-", color=col, lw=2, label=f"{k} {rec.sweep}")
    for c in s.curves:
        p = transform_points(B, c.points); ax.plot(p[:, 0], p[:, 1], "-", color=col, lw=0.5)
    h = s.hull
    for g in getattr(h, "geoms", [h]):
        if not g.is_empty:
            x, y = g.exterior.xy; hp = transform_points(B, np.column_stack([x, y])); ax.plot(hp[:, 0], hp[:, 1], ":", color=col, lw=0.8)
ax.set_aspect("equal"); ax.legend(fontsize=7)
b = np.vstack([transform_points(np.asarray(ex.nodes[k].truth_body_pose, float), np.zeros((1, 2))) for k in nodes])
ax.set_xlim(b[:, 0].min() - 2.5, b[:, 0].max() + 2.5); ax.set_ylim(b[:, 1].min() - 2.5, b[:, 1].max() + 2.5)
fig.savefig(out, dpi=90)
