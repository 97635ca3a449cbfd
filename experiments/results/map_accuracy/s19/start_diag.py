import glob, numpy as np, json
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mapping.node_geometry import node_geometry
from mhmap.mapping.junction import start_heading_offset
from mhmap.geometry.poses import wrap_angle
sen = SpatialSensor(MhmapConfig())
res = {"front": [], "back": [], "both": [], "front_wide": [], "mean_fb": []}
def axis(c, lo, hi):
    return start_heading_offset(c, lo, hi)
for d in sorted(glob.glob("/work/s19/gen_nom_tuning/runs/*/")):
    ex = Experience.load(d + "experience.npz")
    st = ex.meta["start"]; th0 = st[2] if not isinstance(st, dict) else st["theta"]
    n0, n1 = ex.nodes[0], ex.nodes[1]
    ideal = float(wrap_angle(th0 - n0.truth_gpac_pose[2]))
    c0 = node_geometry(n0, sen.process(n0)).curve; c1 = node_geometry(n1, sen.process(n1)).curve
    f = axis(c0, 0.25, 0.75); b = axis(c1, 0.25, 0.75)
    res["front"].append(f - ideal); res["back"].append(b - ideal)
    res["front_wide"].append(axis(c0, 0.1, 0.9) - ideal)
    res["mean_fb"].append(0.5 * (f + b) - ideal)
    # both curves' middles pooled
    both = np.vstack([c0, c1])
    q = both - both.mean(0); dd = np.linalg.svd(q, full_matrices=False)[2][0]
    if dd[0] < 0: dd = -dd
    res["both"].append(float(np.arctan2(dd[1], dd[0])) - ideal)
for k, v in res.items():
    v = np.array(v); print(f"{k:11s} n {len(v)} mean {v.mean():+.4f} sd {v.std():.4f} rms {np.sqrt((v**2).mean()):.4f} max {np.abs(v).max():.4f}")
print("--- pooled variants")
res2 = {"pool_mid": [], "pool_10_90": [], "pool_whole": []}
def pooled(cs, lo, hi):
    pts = []
    for c in cs:
        L = np.r_[0.0, np.cumsum(np.hypot(*np.diff(c, axis=0).T))]
        pts.append(c[(L >= lo * L[-1]) & (L <= hi * L[-1])])
    q = np.vstack(pts); q = q - q.mean(0); dd = np.linalg.svd(q, full_matrices=False)[2][0]
    if dd[0] < 0: dd = -dd
    return float(np.arctan2(dd[1], dd[0]))
for d in sorted(glob.glob("/work/s19/gen_nom_tuning/runs/*/")):
    ex = Experience.load(d + "experience.npz")
    st = ex.meta["start"]; th0 = st[2] if not isinstance(st, dict) else st["theta"]
    n0, n1 = ex.nodes[0], ex.nodes[1]
    ideal = float(wrap_angle(th0 - n0.truth_gpac_pose[2]))
    c0 = node_geometry(n0, sen.process(n0)).curve; c1 = node_geometry(n1, sen.process(n1)).curve
    res2["pool_mid"].append(pooled([c0, c1], 0.25, 0.75) - ideal)
    res2["pool_10_90"].append(pooled([c0, c1], 0.1, 0.9) - ideal)
    res2["pool_whole"].append(pooled([c0, c1], 0.0, 1.0) - ideal)
for k, v in res2.items():
    v = np.array(v); print(f"{k:11s} n {len(v)} mean {v.mean():+.4f} sd {v.std():.4f} rms {np.sqrt((v**2).mean()):.4f} max {np.abs(v).max():.4f}")
