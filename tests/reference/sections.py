"""Independent reference for the exported controller's second-order sections (export test (c)).

Reads JSON from stdin:
  {"blocks": [{"continuous": {"a": [[..]], "b": [..], "c": [..], "d": x},   # realisation
               "factors": [{"num": [..], "den": [..]}, ..] or null}, ..],  # its rational factors
   "method": "bilinear" | "zoh",
   "dt": T',        # scipy's step: T' (Tustin, pre-warped if asked) or T (ZOH)
   "t": T, "omega": [..]}   # responses at z = exp(j w T)
Prints {"blocks": [{"whole": {"re": [..], "im": [..]},
                    "zeros": [[re, im], ..], "poles": [[re, im], ..]}, ..]}:

- whole: scipy.signal.cont2discrete of the continuous realisation (bilinear with step T', or
  zoh), its transfer function Cd (zI - Ad)^-1 Bd + Dd evaluated with numpy;
- zeros, poles: the discrete block's finite zeros and its poles (the test assigns them to
  the exported sections and compares each section's response with theirs):
  bilinear: scipy.signal.bilinear_zpk(z, p, k, fs=1/T') of the continuous zeros and poles,
            these from scipy.signal.tf2zpk of each factor (numpy.roots), or of the
            realisation by scipy.signal.ss2zpk when no factors are given;
  zoh:      poles exp(p T) of the continuous poles (as above); zeros of the zoh
            realisation: numpy.linalg.eigvals(Ad - Bd Cd / Dd) when Dd != 0, else the
            finite generalized eigenvalues (QZ, scipy.linalg.eigvals) of the Rosenbrock
            pencil [[Ad, Bd], [Cd, Dd]] - z [[I, 0], [0, 0]].
"""
import json
import sys

import numpy as np
from scipy import linalg, signal


def continuous_zpk(block):
    facs = block.get("factors")
    if facs is None:
        c = block["continuous"]
        n = len(c["b"])
        a = np.array(c["a"], dtype=float).reshape(n, n)
        b = np.array(c["b"], dtype=float).reshape(n, 1)
        cc = np.array(c["c"], dtype=float).reshape(1, n)
        z, p, k = signal.ss2zpk(a, b, cc, np.array([[c["d"]]]))
        return np.asarray(z), np.asarray(p), float(k)
    zs, ps, k = [], [], 1.0
    for f in facs:
        z, p, kf = signal.tf2zpk(f["num"], f["den"])
        zs.extend(z)
        ps.extend(p)
        k *= kf
    return np.array(zs, dtype=complex), np.array(ps, dtype=complex), k


def realisation(block):
    c = block["continuous"]
    n = len(c["b"])
    return (
        np.array(c["a"], dtype=float).reshape(n, n),
        np.array(c["b"], dtype=float).reshape(n, 1),
        np.array(c["c"], dtype=float).reshape(1, n),
        np.array([[c["d"]]], dtype=float),
    )


def main():
    q = json.load(sys.stdin)
    t, dt, method = q["t"], q["dt"], q["method"]
    omega = np.array(q["omega"], dtype=float)
    out = []
    for blk in q["blocks"]:
        a, b, c, d = realisation(blk)
        n = a.shape[0]
        ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), dt, method=method)
        whole = [
            complex((cd @ np.linalg.solve(np.exp(1j * w * t) * np.eye(n) - ad, bd) + dd)[0, 0])
            for w in omega
        ]
        zc, pc, kc = continuous_zpk(blk)
        if method == "bilinear":
            zd, pd, _ = signal.bilinear_zpk(zc, pc, kc, fs=1.0 / dt)
        else:
            pd = np.exp(pc * t)
            if dd[0, 0] != 0.0:
                # Biproper: the zeros are the eigenvalues of Ad - Bd Cd / Dd (the pencil
                # below is much worse conditioned on these realisations).
                zd = np.linalg.eigvals(ad - bd @ cd / dd[0, 0])
            else:
                m = np.block([[ad, bd], [cd, dd]])
                nn = np.zeros_like(m)
                nn[:n, :n] = np.eye(n)
                ev = linalg.eigvals(m, nn)
                zd = ev[np.isfinite(ev)]
        out.append(
            {
                "whole": {"re": [x.real for x in whole], "im": [x.imag for x in whole]},
                "zeros": [[float(x.real), float(x.imag)] for x in np.asarray(zd, dtype=complex)],
                "poles": [[float(x.real), float(x.imag)] for x in np.asarray(pd, dtype=complex)],
            }
        )
    json.dump({"blocks": out}, sys.stdout)


main()
