"""Design the paper's P-621.1CD stage from Python, print Table 2 and plot the loops.

    pip install ./python matplotlib        # from the repository root
    python python/examples/p621.py [OUT_DIR]

Plots the open-loop Bode diagram (paper Fig. 3), |S₁| and |𝒮∞| at κ = 1 and κ̄ (Fig. 4/5)
and the step responses over κ (Fig. 6). With a display the figures are shown; without
one (or with OUT_DIR) they are saved as PNG files (default folder: the current one).
"""

import os
import sys

import matplotlib
import numpy as np

if len(sys.argv) > 1 or (not os.environ.get("DISPLAY") and sys.platform.startswith("linux")):
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import resetshape  # noqa: E402

OUT = sys.argv[1] if len(sys.argv) > 1 else "."
NAMES = {"robust_linear": "robust linear", "cglp": "CgLp", "nonrobust_linear": "non-robust linear"}


def progress(stage, done, total):
    if total:
        print(f"\r{stage or 'tuning'}: {done}/{total}", end="", file=sys.stderr, flush=True)


problem = resetshape.Problem.p621()
d = resetshape.design(problem, progress=progress)
print(file=sys.stderr)

# Table 2 (the CLI's table), then the same numbers from the fields.
print(d.table)
print(f"{'':22}{'KP':>8}{'fc(1) Hz':>10}{'fc(κ̄) Hz':>11}{'PM(1)°':>8}{'PM(κ̄)°':>8}  robust")
for name, part in (("robust linear", d.linear), ("CgLp (paper)", d.cglp),
                   ("CgLp (tuned)", d.cglp_tuned), ("non-robust linear", d.nonrobust_linear)):
    if part is not None:
        print(f"{name:22}{part.kp:8.4f}{part.fc_hz.nominal:10.1f}{part.fc_hz.worst:11.1f}"
              f"{part.pm_deg.nominal:8.1f}{part.pm_deg.worst:8.1f}  {part.robust}")

a = resetshape.analyze(problem, f_min_hz=10.0, f_max_hz=10000.0, points=400)
sim = resetshape.simulate(problem)

figs = {}

# Open-loop Bode diagram (SIDF for the CgLp).
fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
for name, loop in a.loops.items():
    for i, kappa in enumerate(loop.kappa):
        style = "-" if i == 0 else "--"
        label = f"{NAMES[name]}, κ = {kappa:g}"
        ax_m.semilogx(loop.f_hz, loop.mag_db[i], style, label=label)
        ax_p.semilogx(loop.f_hz, loop.phase_deg[i], style, label=label)
ax_m.axhline(0.0, color="k", lw=0.5)
for pm in (problem.to_dict()["requirements"].values()):
    ax_p.axhline(-180.0 + pm, color="grey", lw=0.5, ls=":")
ax_m.set_ylabel("|L| (dB)")
ax_p.set_ylabel("∠L (deg)")
ax_p.set_xlabel("f (Hz)")
ax_p.set_ylim(-270, 0)
ax_m.legend(fontsize=7)
ax_m.set_title("Open loop (CgLp: SIDF)")
figs["bode"] = fig

# Sensitivity |S₁| and pseudo-sensitivity |𝒮∞|.
fig, ax = plt.subplots(figsize=(7, 4))
for name, loop in a.loops.items():
    for i, kappa in enumerate(loop.kappa):
        line, = ax.semilogx(loop.f_hz, 20 * np.log10(loop.s1_abs[i]),
                            label=f"|S₁| {NAMES[name]}, κ = {kappa:g}")
        if name == "cglp":
            ax.semilogx(loop.f_hz, 20 * np.log10(loop.sinf_abs[i]), ":", color=line.get_color(),
                        label=f"|S∞| CgLp, κ = {kappa:g}")
ax.set_xlabel("f (Hz)")
ax.set_ylabel("dB")
ax.legend(fontsize=7)
ax.set_title("Sensitivity S₁ and pseudo-sensitivity S∞")
figs["sensitivity"] = fig

# Step responses over κ.
fig, ax = plt.subplots(figsize=(7, 4))
for case in sim.cases:
    if case.reference.startswith("step"):
        ax.plot(case.t_s * 1e3, case.y,
                label=f"{NAMES[case.controller]}, κ = {case.kappa:g} "
                      f"(overshoot {case.overshoot_pct:.1f} %)")
ax.set_xlim(0, 5)
ax.set_xlabel("t (ms)")
ax.set_ylabel("y (µm)")
ax.legend(fontsize=7)
ax.set_title("Unit step responses")
figs["steps"] = fig

if matplotlib.get_backend().lower() == "agg":
    os.makedirs(OUT, exist_ok=True)
    for name, fig in figs.items():
        path = os.path.join(OUT, f"p621_{name}.png")
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        print(f"wrote {path}")
else:
    plt.show()
