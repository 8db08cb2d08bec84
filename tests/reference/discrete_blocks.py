"""Independent reference for the exported controller's discrete blocks (export test (c)).

Reads JSON from stdin:
  {"blocks": [{"a": [[..]], "b": [..], "c": [..], "d": x}, ...],   # continuous blocks
   "method": "bilinear" | "zoh", "dt": T',                         # scipy's step: T' (Tustin,
                                                                   # pre-warped if asked) or T
   "t": T, "omega": [..]}                                          # evaluated at z = exp(j w T)
Prints {"re": [[..] per block], "im": [[..] per block]}: each block discretised by
scipy.signal.cont2discrete (bilinear = the substitution s = (2/T')(z-1)/(z+1); zoh = the
matrix exponential of the held input), its transfer function Cd (zI - Ad)^-1 Bd + Dd
evaluated with numpy at z = exp(j w T).
"""
import json
import sys

import numpy as np
from scipy import signal


def main():
    q = json.load(sys.stdin)
    out_re, out_im = [], []
    for b in q["blocks"]:
        n = len(b["b"])
        a = np.array(b["a"], dtype=float).reshape(n, n)
        bb = np.array(b["b"], dtype=float).reshape(n, 1)
        c = np.array(b["c"], dtype=float).reshape(1, n)
        d = np.array([[b["d"]]], dtype=float)
        ad, bd, cd, dd, _ = signal.cont2discrete((a, bb, c, d), q["dt"], method=q["method"])
        re, im = [], []
        for w in q["omega"]:
            z = np.exp(1j * w * q["t"])
            h = (cd @ np.linalg.solve(z * np.eye(n) - ad, bd) + dd)[0, 0]
            re.append(float(h.real))
            im.append(float(h.imag))
        out_re.append(re)
        out_im.append(im)
    json.dump({"re": out_re, "im": out_im}, sys.stdout)


main()
