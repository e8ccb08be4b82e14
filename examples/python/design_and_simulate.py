"""Design, compare and simulate from Python: the inverted pendulum's unbounded and
input-bounded Tanaka–Wang designs side by side, then both closed loops from 60 degrees.

    pip install ./crates/tsfc-py matplotlib
    python examples/python/design_and_simulate.py [OUTPUT.png]

Prints a comparison table and writes the plot (default pendulum.png); exits 1 if a design
does not verify or a run misses its scenario's requirements.
"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tsfc  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("pendulum.png")

spec = tsfc.load(ROOT / "examples/pendulum.toml")
res = tsfc.synth(spec, designs=["tw", "tw_bounded"])

print(f"{'design':<12} {'verdict':<10} {'max |K|':>12} {'peak |u| on the certified set':>30}")
for d in res:
    peaks = d.certified_region["peak_inputs"] if d.certified_region else []
    peak = max((p["peak"] for p in peaks), default=float("nan"))
    print(f"{d.name:<12} {d.verdict:<10} {np.abs(d.K).max():>12.4g} {peak:>30.4g}")

sims = [tsfc.simulate(spec, name) for name in ("from_60deg", "from_60deg_bounded")]
fig, (ax_x, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for sim in sims:
    for run in sim:
        if run.label not in ("tanaka-wang", "tanaka-wang-bounded"):
            continue
        ax_x.plot(run.t, np.degrees(run["x1"]), label=run.label)
        ax_u.plot(run.t, run["u"], label=run.label)
ax_x.set_ylabel("angle x1 (deg)")
ax_u.set_ylabel("applied input u")
ax_u.set_xlabel("t (s)")
ax_x.legend(loc="upper right")
ax_u.set_yscale("symlog")
fig.tight_layout()
fig.savefig(out, dpi=100)
print(f"wrote {out}")

ok = all(d.verified for d in res) and all(s.passed for s in sims)
sys.exit(0 if ok else 1)
