"""A small Monte Carlo campaign of the default scenario from Python, and Fig. 4 of *Design
of a versatile space manipulator functional engineering simulator for IOS* drawn with
matplotlib: the end-effector errors of every run against time, with Eq. 7's tolerances and
settle-by time. Runs as a script or cell by cell in Jupyter (each `# %%` is a cell).

    pip install ./python matplotlib      # once, from the repository
    python examples/notebooks/fig4_campaign.py --runs 16 --jobs 2 --out mc-py
"""

# %%
import argparse
import json
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a file, not a window; drop this line in a notebook
import matplotlib.pyplot as plt
import numpy as np

import spacehil

ROOT = Path(__file__).resolve().parents[2]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--scenario", default=ROOT / "config" / "scenarios" / "motion_sync.toml")
parser.add_argument("--runs", type=int, default=8)
parser.add_argument("--jobs", type=int, default=2)
parser.add_argument("--seed", type=int, default=1)
parser.add_argument("--duration", type=float, default=None, help="seconds (default: the scenario's)")
parser.add_argument("--out", default="mc-py", help="campaign folder (resumes if it holds this campaign)")
parser.add_argument("--figure", default="fig4.png")
args = parser.parse_args([] if "__file__" not in globals() else None)

# %% The campaign: threads of this process, the same folder `spacehil montecarlo` writes.
summary = spacehil.montecarlo(args.scenario, runs=args.runs, jobs=args.jobs, seed=args.seed,
                              out=args.out, duration_s=args.duration)
print(f"{summary['successes']} of {summary['runs']} runs met Eq. 7 "
      f"(success rate {summary['success_rate']:.2f})")

# %% Every run's summary, with its error series (t_s, axial_m, normal_m, attitude_deg).
runs = []
for f in sorted(Path(args.out, "runs").glob("*.result.json")):
    record = json.loads(f.read_text())
    if record.get("summary"):
        runs.append(spacehil.RunSummary.from_dict(record["summary"]))
success = tomllib.loads(Path(args.scenario).read_text())["success"]

# %% Fig. 4: the axial, normal and attitude errors against time.
fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
panels = [("axial error [m]", 1, success["position_m"], True),
          ("normal error [m]", 2, success["position_m"], False),
          ("attitude error [deg]", 3, success["attitude_deg"], False)]
for ax, (label, col, tol, signed) in zip(axes, panels):
    for r in runs:
        e = r.error_series
        ax.plot(e[:, 0], e[:, col], lw=0.8, color="tab:green" if r.success else "tab:red")
    ax.axhline(tol, ls="--", color="k", lw=0.8)
    if signed:
        ax.axhline(-tol, ls="--", color="k", lw=0.8)
    ax.axvline(success["settle_by_s"], ls=":", color="k", lw=0.8)
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
axes[0].set_title(f"{len(runs)} runs of {Path(args.scenario).name}: green met Eq. 7, red did not")
axes[-1].set_xlabel("time [s]")
settle = [r.settle_time_s for r in runs if r.settle_time_s is not None]
if settle:
    print(f"settle times: median {np.median(settle):.1f} s, worst {max(settle):.1f} s")
fig.tight_layout()
fig.savefig(args.figure, dpi=120)
print(f"Fig. 4 -> {args.figure}")
