"""Independent reference for the closed-loop stability of the sampled loop (`export`'s
stability test, resetshape::stability::sampled_base_linear).

Reads JSON from stdin:
  {"controller": [{"a": [[..]], "b": [..], "c": [..], "d": x}, ...],   # continuous, in series
   "plant": {"a": .., "b": .., "c": .., "d": ..},
   "fs_hz": f, "method": "tustin" | "zoh", "prewarp_hz": p | null, "delay": bool,
   "kappas": [..]}
Prints {"results": [{"kappa": k, "pole_modulus_max": r, "stable": bool}]}: each controller
block discretised by control.sample_system (method, prewarp_frequency), the plant by
scipy.signal.cont2discrete (ZOH), the one-sample computational delay as the discrete
state space (0, 1, 1, 0); the blocks in series by control.series, kappa * loop closed by
control.feedback(., 1) (negative feedback), and the poles by control.poles (numpy's
eigenvalues of the closed loop's A). Stable iff every |pole| < 1.
"""
import json
import sys

import numpy as np
import control
from scipy.signal import cont2discrete


def ss(b):
    n = len(b["b"])
    return (np.array(b["a"], dtype=float).reshape(n, n),
            np.array(b["b"], dtype=float).reshape(n, 1),
            np.array(b["c"], dtype=float).reshape(1, n),
            np.array([[b["d"]]], dtype=float))


def main():
    q = json.load(sys.stdin)
    t = 1.0 / q["fs_hz"]
    kw = {}
    if q["method"] == "tustin" and q.get("prewarp_hz"):
        kw["prewarp_frequency"] = 2 * np.pi * q["prewarp_hz"]
    loop = control.ss([], [], [], [[1.0]], t)
    for b in q["controller"]:
        a, bb, c, d = ss(b)
        if a.shape[0] == 0:
            loop = loop * float(d[0, 0])
        else:
            loop = control.series(loop, control.sample_system(control.ss(a, bb, c, d), t,
                                                              method=q["method"], **kw))
    if q["delay"]:
        loop = control.series(loop, control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], t))
    phi, gamma, c, d, _ = cont2discrete(ss(q["plant"]), t, method="zoh")
    loop = control.series(loop, control.ss(phi, gamma, c, d, t))
    out = []
    for k in q["kappas"]:
        cl = control.feedback(k * loop, 1)
        r = float(np.max(np.abs(control.poles(cl))))
        out.append({"kappa": k, "pole_modulus_max": r, "stable": bool(r < 1.0)})
    json.dump({"results": out}, sys.stdout)


main()
