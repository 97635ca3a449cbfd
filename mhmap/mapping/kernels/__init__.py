"""numba kernels of curve registration (section 6.2.2, eqs. 6.4–6.5) and of the skeleton's pixel
tree and polyline smoothing (:mod:`.skeleton_tree`, :mod:`.polyline`, section 7.2.2).

Small, typed loops compiled with ``cache=True``; each has a plain-numpy twin of the same name in
:mod:`mhmap.mapping.kernels_ref` (tests check equivalence, ``mhmap bench kernels`` the speed).

Conventions shared by both modules:

* Curves are (n, 2) float64 arrays; tangent angles are (n,) float64 arrays.
* The closest point is found by brute force; of equally close points the first wins.
* A match is kept when its distance is ``<= max_dist`` (D = 0.2) and the wrapped tangent
  difference is ``<= angle_gate`` (π/4). ``period`` chooses how tangents compare: 2π for
  directed curves, π for undirected ones (a curve and its reverse then match);
  :mod:`mhmap.mapping.icp` documents which one the mapper uses.
* Bidirectional matching (section 6.2.2): every point of A is matched to its closest point of B,
  then every point of B to its closest of A; pairs (i_a, i_b) found both ways are kept once.
  Order: the A→B pairs by i_a, then the new B→A pairs by i_b.
"""

from .gauss_newton import (  # noqa: F401 (one namespace: kernels.name)
    gicp_weights,
    weighted_cost,
    host_pose_jac,
    params_pose_jac,
    gn_normal,
    prior_delta,
    prior_cost,
    add_prior,
    solve_small,
    gn_minimize_prior,
    gn_minimize,
    interior_pairs,
    _placed,
    icp_gn_prior,
    icp_gn_many_prior,
    icp_full_prior,
    icp_gn,
    icp_gn_many,
    placed_cost,
    LM_MAX_INNER,
    LM_MAX_TRIES,
    LM_STEP_TOL,
    CYCLE_TOL)
from .matching import (  # noqa: F401
    wrap_period,
    closest_indices,
    _within_brute,
    closest_within,
    _gated,
    _gated_brute,
    match_pairs,
    host_grid,
    match_pairs_on_grid,
    _pair_info,
    gicp_cost,
    closest_sample,
    min_distance,
    GRID_MARGIN)
from .overlap import branch_scores, divergence_code, overlap_metrics, overlap_metrics_on_grid, pairwise_sum  # noqa: F401,E402
from .skeleton_tree import mst_edges, prune_spurs, tree_adjacency, tree_chains  # noqa: F401,E402
from .polyline import extend_tip, resample_polyline, smooth_polyline, tip_tangent  # noqa: F401,E402
