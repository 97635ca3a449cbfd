"""How well the joint-only slip flags find the true anchor slides, over recorded walk runs.

    python experiments/slip_flags.py RUN_DIR_OR_RUN_JSON [...] [--slide 0.2]

Reads each ``run.json`` written by ``mhmap walk`` / ``experiments/gait_matrix.py`` (its steps hold
the gait's stage log and, from the harness, ``true_anchor_slide``: how far the front anchor's
segments moved while they were meant to hold). For the ok-or-slipped steps with a front anchor it
prints, per threshold of the weak-contact ratio (``SlipConfig.weak_anchor``, section 4.2) and
of the logged reference spread (``reference_spread``): how many steps it flags, how many of those slid more
than ``--slide`` metres, and how many slides it misses. Hook anchors are left out (their
amplitude is a curl, not a width)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mhmap.control.slip import weak_contact_ratio  # noqa: E402


def steps_of(paths):
    for p in paths:
        p = Path(p)
        files = [p] if p.is_file() else sorted(p.rglob("run.json"))
        for f in files:
            for st in json.loads(f.read_text()).get("steps", []):
                sl, g = st.get("true_anchor_slide"), st.get("stages", {})
                if not sl or st.get("status") not in ("ok", "slipped") or "front_anchor" not in g:
                    continue
                ratio = weak_contact_ratio(g["front_anchor"], g.get("back_anchor", {}).get("amplitudes_back"))
                if ratio is None:
                    continue
                yield {"slide": float(sl["front"]["max"]), "ratio": ratio,
                       "spread": float(g.get("reference_spread", 0.0))}


def table(rows, slide: float) -> str:
    bad = [r["slide"] > slide for r in rows]
    out = [f"{len(rows)} steps, {sum(bad)} with a front-anchor slide > {slide} m"]
    for name, key, ths, below in (("weak ratio <", "ratio", (0.3, 0.4, 0.5), True),
                                  ("spread >", "spread", (0.2, 0.3, 0.5), False)):
        for t in ths:
            flag = [(r[key] < t) if below else (r[key] > t) for r in rows]
            tp = sum(f and b for f, b in zip(flag, bad))
            out.append(f"  {name} {t}: flags {sum(flag)}, slid {tp}, missed {sum(bad) - tp}, "
                       f"false {sum(flag) - tp} of {len(rows) - sum(bad)}")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--slide", type=float, default=0.2)
    a = ap.parse_args(argv)
    rows = list(steps_of(a.runs))
    if not rows:
        print("slip_flags: no steps with ground-truth anchor slides in", a.runs, file=sys.stderr)
        return 1
    print(table(rows, a.slide))
    return 0


if __name__ == "__main__":
    sys.exit(main())
