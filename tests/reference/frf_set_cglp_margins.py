"""Reference for the CgLp over a set of measured plants: each member's SIDF loop margins at
one gain by python-control (control.frd, control.margin), and each member's eq. (8) gain
KP*_m with the binding member determined here from the samples.

stdin: {"kp", "pm_min_deg", "kappa_max", "pi2": {"fi_hz", "fi2_hz"},
        "notch": {"f_hz", "zeta_num", "zeta_den"}, "cglp": {"fr_hz", "ff_hz", "gamma"},
        "members": [{"omega": [...], "re": [...], "im": [...]}]}
stdout: {"results": [{"wcp_hz", "pm_deg", "kp_star", "f_upper_hz"}], "binding": i}

The loop is KP·𝒞1·C·P_m: C = PI²·notch written out from the configuration's values, 𝒞1
the CgLp's SIDF in the closed form of Saikumar, Sinha & HosseinNia 2019 (docs/method.md
eq. 16: R1 = (1 + jθ(ω))/(jω/ωr + 1), lead zero at α·ωr, α = sqrt(1 + θ∞²)), P_m the
member's samples. KP*_m = 1/(κ̄·|L̂(jω_B)|) with ω_B the upper edge of the highest band
where the phase of L̂ is at or above −180° + φm (Proposition 1), the edge found by linear
interpolation of the unwrapped phase in ln ω between the samples and |L̂| interpolated
the same way in ln|L̂|.
"""
import json
import math
import sys

import control
import numpy as np

req = json.load(sys.stdin)
wi = 2 * math.pi * req["pi2"]["fi_hz"]
wi2 = 2 * math.pi * req["pi2"]["fi2_hz"]
n = req["notch"]
wn = 2 * math.pi * n["f_hz"]
g = req["cglp"]["gamma"]
wr = 2 * math.pi * req["cglp"]["fr_hz"]
wf = 2 * math.pi * req["cglp"]["ff_hz"]
theta_inf = 4 * (1 - g) / (math.pi * (1 + g))
alpha = math.sqrt(1 + theta_inf**2)
level = -math.pi + math.radians(req["pm_min_deg"])


def cglp_sidf(w):
    e = np.exp(-math.pi * wr / w)
    theta = 2 * w**2 * (1 - g) * (1 + e) / (math.pi * (1 + g * e) * (w**2 + wr**2))
    s = 1j * w
    return (1 + 1j * theta) / (s / wr + 1) * (s / (alpha * wr) + 1) / (s / wf + 1)


def upper_edge(w, factors):
    """ω_B and |L̂(jω_B)| of the highest closed band of ∠L̂ ≥ level, L̂ the product of
    `factors`; the phase is the sum of each factor's unwrapped phase (each starts near 0
    or in (−90°, 0) at low frequency, so no 2π ambiguity)."""
    shape = np.prod(factors, axis=0)
    ph = sum(np.unwrap(np.angle(f)) for f in factors)
    lw, lm = np.log(w), np.log(np.abs(shape))
    above = ph >= level
    edge = None
    for k in range(1, len(w)):
        if above[k - 1] and not above[k]:  # a falling crossing closes a band
            opened = np.any(~above[:k])  # the band has a rising edge before it
            if opened:
                t = (level - ph[k - 1]) / (ph[k] - ph[k - 1])
                edge = (math.exp(lw[k - 1] + t * (lw[k] - lw[k - 1])),
                        math.exp(lm[k - 1] + t * (lm[k] - lm[k - 1])))
    return edge


out = []
for m in req["members"]:
    w = np.asarray(m["omega"])
    p = np.asarray(m["re"]) + 1j * np.asarray(m["im"])
    s = 1j * w
    factors = [
        1 + wi / s,
        1 + wi2 / s,
        (s * s + 2 * n["zeta_num"] * wn * s + wn * wn)
        / (s * s + 2 * n["zeta_den"] * wn * s + wn * wn),
        cglp_sidf(w),
        p,
    ]
    shape = np.prod(factors, axis=0)
    w_b, mag_b = upper_edge(w, factors)
    loop = control.frd(req["kp"] * shape, w)
    gm, pm, wcg, wcp = control.margin(loop)
    out.append({
        "wcp_hz": float(wcp) / (2 * math.pi),
        "pm_deg": float(pm),
        "kp_star": 1.0 / (req["kappa_max"] * mag_b),
        "f_upper_hz": w_b / (2 * math.pi),
    })
binding = int(np.argmin([r["kp_star"] for r in out]))
json.dump({"results": out, "binding": binding}, sys.stdout)
