import pickle, sys, numpy as np
import matplotlib; matplotlib.use("Agg"); import matplotlib.pyplot as plt
from mhmap.explore.frontier import hypotheses
from mhmap.explore.planner import RoutePlanner, _resample
from mhmap.geometry.poses import transform_points
s = pickle.load(open(sys.argv[1] + '/explore_state.pkl', 'rb'))
ex = s['explorer']
views = hypotheses(ex.mapper)
fr = ex.open_frontiers(views)
v = views[0]
body = ex.body_local()
rp = RoutePlanner(v, ex.last.node, body, ex.ecfg, [f.xy for f in fr])
fig, ax = plt.subplots(figsize=(8, 8))
for u, w in rp.graph.edges():
    ax.plot(*rp.P[[u, w]].T, 'c-', lw=1)
for n in rp.graph:
    if rp.graph.degree(n) >= 3:
        ax.plot(*rp.P[n], 'k*', ms=8)
ax.plot(*rp.body.T, 'r-', lw=3); ax.plot(*rp.body[-1], 'ro', ms=8)
print('L', rp.body_arc[-1], 'head', np.round(rp.body[-1], 2), 'tail', np.round(rp.body[0], 2))
for f in fr:
    p = rp.plan(f.xy)
    print('frontier', np.round(f.xy, 2), p.kind, p.move, 'travel', round(p.travel, 2))
    ax.plot(*p.route.points.T, 'g--'); ax.plot(*f.xy, 'gx', ms=10)
    for n in p.route.nodes:
        if rp.graph.degree(n) >= 3:
            print('   junction node', n, np.round(rp.P[n], 2), [(round(r, 2), np.round(d, 2).tolist(), len(c)) for c, r, d, _ in rp._arms(n)])
ax.set_aspect('equal'); fig.savefig(sys.argv[2], dpi=90)
for f in fr:
    p = rp.plan(f.xy); print('steers', np.round(f.xy,2), p.clear_steers)
