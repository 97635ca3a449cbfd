"""The gait's must-show matrix of issue 3, in Bullet, one case at a time (never in parallel).

    python experiments/gait_matrix.py --out /tmp/gm [--cases straight,T_side,L_left,60_left,widths,dead_end]
                                      [--steps 20] [--width-steps 5]

Each case runs ``sim.commands.walk.walk`` (the code behind ``mhmap walk``), writes its run
directory under ``--out`` and a line of ``matrix.json``; the table is printed at the end (and
can be re-printed from the saved results with ``--table-only``). Figures:

* straight: 10 forward steps (true GPAC travel ≥ 2.5 m, estimate within 15 %), then 10 backward
  steps (true GPAC back within 0.5 m of its start).
* T_side / L_left / 60_left: 20 forward steps; "passed" = the true GPAC frame's arc-length
  position along the centreline is beyond the junction or bend vertex (+ half the pipe width);
  "unrecovered" = the run ends in a non-ok step or the last 3 steps made < 0.1 m of true progress,
  unless one of the last 4 steps is a stall with the true head tip at a dead end of the truth
  graph (the correct outcome, or the back-off cycle that verifies it; ``dead_end_stall``).
* ``--start-shift DX``: the junction worlds' start moved DX m along its heading.
* widths 0.3/0.4/0.6 m (builder.straight_pipe): a few forward steps with the default GaitConfig.
* dead_end: a pipe ending 1.2 m ahead of the head; first step whose true head tip is within
  5 cm of the end wall vs the first step reported "stalled".
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from shapely.geometry import LineString, Point  # noqa: E402

from sim.commands.walk import walk  # noqa: E402
from sim.truth import truth_of  # noqa: E402
from sim.worlds import builder, load_world  # noqa: E402


def _statuses(steps):
    out = {}
    for s in steps:
        out[s["status"]] = out.get(s["status"], 0) + 1
    return out


def _progress(step):
    print(f"    step {step['index']:2d} {step['action']} {step['status']:13s} est {step['travel_est']:+.3f} "
          f"true {step['travel_true']:+.3f}  spread {step['reference_spread']}  ({step['wall_s']} s)", flush=True)


GAIT = None       # GaitConfig overrides from --gait (None = the defaults)


def gait_with(over: dict):
    """GaitConfig with ``over`` = {section: {field: value}} applied (JSON lists become tuples)."""
    from dataclasses import replace

    from mhmap.config.gait import GaitConfig
    base = GaitConfig()
    return replace(base, **{sec: replace(getattr(base, sec), **{k: tuple(v) if isinstance(v, list) else v
                                                              for k, v in kw.items()})
                            for sec, kw in over.items()})

START_SHIFT = 0.0  # --start-shift: the junction worlds' start moved this far along its heading [m]


def shifted_start(w, dx: float):
    """The world with its start pose moved ``dx`` metres along the start heading (a robustness
    variant of the same walls: the gait is chaotic in bends, one start is one sample)."""
    if dx == 0.0:
        return w
    x, y, th = (float(v) for v in w.start)
    return dataclasses.replace(w, start=np.array([x + dx * math.cos(th), y + dx * math.sin(th), th]))


def case_straight(out, n):
    w = load_world("straight")
    s = walk(w, "f" * n + "b" * n, seed=0, out=out / "straight", progress=_progress, gait=GAIT)
    rows = s["rows"]
    p0, pf, pb = (np.array([rows[i]["true_x"], rows[i]["true_y"]]) for i in (0, n, 2 * n))
    e0, ef = (np.array([rows[i]["est_x"], rows[i]["est_y"]]) for i in (0, n))
    true_f, est_f = float(np.linalg.norm(pf - p0)), float(np.linalg.norm(ef - e0))
    ret = float(np.linalg.norm(pb - p0))
    est_ret = float(np.linalg.norm(np.array([rows[2 * n]["est_x"], rows[2 * n]["est_y"]]) - e0))
    return {"case": "straight", "steps": f"{n}f+{n}b", "true_fwd_m": true_f, "est_fwd_m": est_f,
            "est_err_pct": 100 * abs(est_f - true_f) / max(true_f, 1e-9), "return_dist_m": ret,
            "est_return_dist_m": est_ret, "statuses_f": _statuses(s["steps"][:n]), "statuses_b": _statuses(s["steps"][n:]),
            "heading_err_max": _heading_err(rows), "per_step_s": s["per_step_s"],
            "spread": [x["reference_spread"] for x in s["steps"]],
            "est_minus_true": [round(x["travel_est"] - x["travel_true"], 3) for x in s["steps"]],
            "pass": bool(true_f >= 2.5 and abs(est_f - true_f) <= 0.15 * true_f and ret <= 0.5)}


def _heading_err(rows):
    d = [math.atan2(math.sin(r["est_theta"] - r["true_theta"]), math.cos(r["est_theta"] - r["true_theta"])) for r in rows]
    return float(np.max(np.abs(d)))


def _corner_s(line: LineString):
    """Arc-length position of the polyline vertex with the sharpest turn (the bend/junction)."""
    c = np.asarray(line.coords)
    best, s_best = 0.0, None
    for k in range(1, len(c) - 1):
        a, b = c[k] - c[k - 1], c[k + 1] - c[k]
        turn = abs(math.atan2(a[0] * b[1] - a[1] * b[0], a @ b))
        if turn > best:
            best, s_best = turn, line.project(Point(*c[k]))
    return s_best


def dead_end_stall(step, dead_ends, width, margin=0.1) -> bool:
    """A "stalled" step whose true head tip came within width/2 + ``margin`` of a dead end of
    the truth graph (a centreline end, width/2 before the end wall) during the step."""
    if step["status"] != "stalled" or len(dead_ends) == 0:
        return False
    pts = np.asarray(step.get("true_head_tip_path") or [step["true_head_tip"]], float).reshape(-1, 2)
    d = np.linalg.norm(pts[:, None, :] - np.asarray(dead_ends, float)[None, :, :], axis=2)
    return bool(d.min() <= width / 2 + margin)


def case_junction(out, name, n):
    w = shifted_start(load_world(name), START_SHIFT)
    t = truth_of(w)
    start = Point(*w.start[:2])
    if len(t.junctions):
        jx = t.junctions[0]
        # T junction: the GPAC frame beyond the junction along the straight-on pipe (+x)
        s = walk(w, "f" * n, seed=0, out=out / name, progress=_progress, gait=GAIT)
        xs = [r["true_x"] for r in s["rows"]]
        passed = max(xs) > jx[0] + w.pipe_width / 2
        where = f"max true GPAC x {max(xs):.2f} (junction x {jx[0]:.2f})"
    else:
        line = max((LineString(c) for c in t.centreline), key=lambda L: L.length)
        if line.project(start) > line.length / 2:          # orient the line from the start
            line = LineString(np.asarray(line.coords)[::-1])
        sc = _corner_s(line)
        s = walk(w, "f" * n, seed=0, out=out / name, progress=_progress, gait=GAIT)
        prog = [line.project(Point(r["true_x"], r["true_y"])) for r in s["rows"]]
        passed = max(prog) > sc + w.pipe_width / 2
        where = f"max true GPAC arc {max(prog) - sc:+.2f} m past the bend vertex"
    steps = s["steps"]
    last3 = sum(st["travel_true"] for st in steps[-3:])
    at_end = [dead_end_stall(st, t.dead_ends, w.pipe_width) for st in steps]
    # a stall with the true head tip at a dead end is the correct outcome, not a failure; with the
    # back-off before a dead end (RecoveryConfig.backoff) the run may end inside the back-off
    # cycle at it (stall, stall, back, approach): a dead-end stall within the last 4 steps
    unrec = not any(at_end[-4:]) and (steps[-1]["status"] != "ok" or last3 < 0.1)
    return {"case": name, "steps": f"{n}f", "passed": bool(passed), "where": where,
            "statuses": _statuses(steps), "last3_true_m": float(last3), "unrecovered": bool(unrec),
            "dead_end_stalls": [i for i, a in enumerate(at_end) if a],
            "travel_true_m": s["travel_true"], "travel_est_m": s["travel_est"],
            "heading_err_max": _heading_err(s["rows"]), "per_step_s": s["per_step_s"],
            "pass": bool(passed and not unrec)}


def _slide_diag(steps):
    """Per-step slip diagnosis: est − true travel, the harness's true front/rear anchor slides
    (``true_anchor_slide``, ground truth, never seen by the controller) and the joint-only
    ``front_anchor_deform`` candidate slip signal."""
    out = []
    for st in steps:
        sl = st.get("true_anchor_slide") or {}
        out.append({"i": st["index"], "status": st["status"],
                    "est_minus_true": round(st["travel_est"] - st["travel_true"], 3),
                    "front_slide": (sl.get("front") or {}).get("max"),
                    "rear_slide": (sl.get("rear") or {}).get("max"),
                    "deform": st["stages"].get("front_anchor_deform")})
    return out


def case_width(out, width, n):
    w = builder.straight_pipe(width=width)
    path = out / f"straight_w{width:g}.json"
    w.save(path)
    s = walk(load_world(str(path)), "f" * n, seed=0, out=out / f"width_{width:g}", progress=_progress, gait=GAIT)
    amps = [st["stages"].get("front_anchor", {}).get("amplitude") for st in s["steps"]]
    rows = s["rows"]
    true_t, est_t = s["travel_true"], s["travel_est"]
    return {"case": f"width_{width:g}", "steps": f"{n}f", "statuses": _statuses(s["steps"]), "initial": s["initial_anchor"],
            "front_amps": amps, "travel_true_m": true_t, "travel_est_m": est_t,
            "est_err_pct": 100 * abs(est_t - true_t) / max(true_t, 1e-9), "per_step_s": s["per_step_s"],
            "per_step": _slide_diag(s["steps"]),
            "pass": bool(s["initial_anchor"] == "ok" and all(st["status"] == "ok" for st in s["steps"])
                         and true_t > 0.2 * n)}


def case_dead_end(out, n, ahead=1.2):
    back = 5.0
    head0 = -1.8 + 3.0
    w = builder.straight_pipe(length=back + head0 + ahead, back=back, name="dead_end")
    path = out / "dead_end.json"
    w.save(path)
    end_x = head0 + ahead
    s = walk(load_world(str(path)), "f" * n, seed=0, out=out / "dead_end", progress=_progress, stop_on_stall=True, gait=GAIT)
    tips = [st["true_head_tip_x_range"][1] for st in s["steps"]]
    reach = next((i for i, x in enumerate(tips) if x > end_x - 0.05), None)
    stall = next((i for i, st in enumerate(s["steps"]) if st["status"] == "stalled"), None)
    return {"case": "dead_end", "steps": f"{n}f", "end_x": end_x, "head_tip_x": [round(x, 3) for x in tips],
            "first_step_at_wall": reach, "first_stalled_step": stall, "rest_tip_x": [st["true_head_tip"][0] for st in s["steps"]], "statuses": _statuses(s["steps"]),
            "per_step_s": s["per_step_s"],
            "pass": bool(stall is not None and reach is not None and stall <= reach + 1)}


def case_slip(out, n, scale=0.4):
    """Provoked slip: every front anchor at ``scale`` × the amplitude Algorithm 5 found."""
    s = walk(load_world("straight"), "f" * n, seed=0, out=out / "slip", gait=gait_with({"anchor": {"amp_scale": scale}}),
             progress=_progress)
    st = s["steps"]
    return {"case": "slip_weak_anchor", "steps": f"{n}f", "amp_scale": scale,
            "spread": [x["reference_spread"] for x in st],
            "est_minus_true": [round(x["travel_est"] - x["travel_true"], 3) for x in st],
            "statuses": _statuses(st), "pass": bool(any(x["status"] == "slipped" for x in st))}


def table(results):
    print()
    print(f"{'case':18s} {'steps':8s} {'pass':5s} figures")
    for r in results:
        fig = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items() if k not in ("case", "steps", "pass")}
        print(f"{r['case']:18s} {r['steps']:8s} {str(r['pass']):5s} {json.dumps(fig)}")


def markdown(results, title="Gait matrix (issue 3), Bullet") -> str:
    """The table as markdown (one row per case, its figures as compact JSON)."""
    lines = [f"# {title}", "", "Produced by `python experiments/gait_matrix.py --out DIR --md experiments/results/gait_matrix.md`.",
             "", "| case | steps | pass | figures |", "|---|---|---|---|"]
    for r in results:
        fig = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items() if k not in ("case", "steps", "pass")}
        lines.append(f"| {r['case']} | {r['steps']} | {r['pass']} | `{json.dumps(fig)}` |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="/tmp/gait_matrix")
    ap.add_argument("--cases", default="straight,T_side,L_left,60_left,widths,dead_end")
    ap.add_argument("--steps", type=int, default=20, help="steps in the junction worlds")
    ap.add_argument("--straight-steps", type=int, default=10)
    ap.add_argument("--width-steps", type=int, default=5)
    ap.add_argument("--dead-end-steps", type=int, default=5)
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--md", default=None, help="also write the table as markdown to this file")
    ap.add_argument("--gait", default=None,
                    help='GaitConfig overrides by section as JSON, e.g. \'{"recovery": {"curl_biases": [0.2], "curl_move": null}}\'')
    ap.add_argument("--start-shift", type=float, default=0.0,
                    help="move the junction worlds' start this far along its heading [m]")
    ap.add_argument("--label", default="", help="suffix of the case names in the table (e.g. the variant)")
    a = ap.parse_args(argv)
    global GAIT, START_SHIFT
    START_SHIFT = float(a.start_shift)
    if a.gait:
        GAIT = gait_with(json.loads(a.gait))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / "matrix.json"
    results = json.loads(store.read_text()) if store.exists() else {}
    if not a.table_only:
        for case in a.cases.split(","):
            t0 = time.time()
            print(f"== {case}", flush=True)
            if case == "straight":
                rs = [case_straight(out, a.straight_steps)]
            elif case in ("T_side", "L_left", "60_left"):
                rs = [case_junction(out, f"{case}_junction", a.steps)]
            elif case == "widths":
                rs = [case_width(out, w, a.width_steps) for w in (0.3, 0.4, 0.6)]
            elif case == "slip":
                rs = [case_slip(out, a.width_steps)]
            elif case == "dead_end":
                rs = [case_dead_end(out, a.dead_end_steps)]
            else:
                raise SystemExit(f"unknown case {case!r}")
            for r in rs:
                if a.label:
                    r["case"] = f"{r['case']} [{a.label}]"
                if a.gait:
                    r["gait"] = json.loads(a.gait)
                r["wall_s"] = round(time.time() - t0, 1)
                results[r["case"]] = r
            store.write_text(json.dumps(results, indent=1, default=float))
    table(list(results.values()))
    if a.md:
        Path(a.md).parent.mkdir(parents=True, exist_ok=True)
        Path(a.md).write_text(markdown(list(results.values())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
