"""Independent reference for the linear (reset-free) loop simulation.

Reads JSON from stdin:
  {"blocks": [{"a": [[..]], "b": [..], "c": [..], "d": x}, ...],   # open loop e -> y, in series
   "dt": h, "n": N,                                                  # grid t = k*h, k = 0..N
   "reference": {"kind": "step", "amplitude": a}
              | {"kind": "sine", "amplitude": a, "f_hz": f}
              | {"kind": "table", "t_s": [..], "r": [..]}}
   "sampled": {"fs_hz": f, "method": "tustin" | "zoh", "prewarp_hz": p | null}  # optional
Prints {"y": [...], "e": [...]}: the unity-feedback closed loop simulated by
python-control (control.feedback + control.forced_response, i.e. scipy's matrix-exponential
lsim with a linearly interpolated input). With "sampled", every block but the last (the
controller blocks) is discretised by control.sample_system with the given method, the last
(the plant) by ZOH, and the discrete closed loop is simulated at t = k/fs.
"""
import json
import sys

import numpy as np
import control


def block(b):
    a = np.array(b["a"], dtype=float).reshape(len(b["b"]), len(b["b"]))
    if a.shape[0] == 0:
        return control.ss([], [], [], [[b["d"]]])
    return control.ss(a, np.array(b["b"], dtype=float).reshape(-1, 1),
                      np.array(b["c"], dtype=float).reshape(1, -1), [[b["d"]]])


def main():
    req = json.load(sys.stdin)
    blocks = [block(b) for b in req["blocks"]]
    smp = req.get("sampled")
    if smp:
        ts = 1.0 / smp["fs_hz"]
        pw = smp.get("prewarp_hz")
        kw = {} if pw is None else {"prewarp_frequency": 2 * np.pi * pw}
        blocks = [control.sample_system(b, ts, method=smp["method"], **kw) for b in blocks[:-1]] \
            + [control.sample_system(blocks[-1], ts, method="zoh")]
    loop = blocks[0]
    for b in blocks[1:]:
        loop = control.series(loop, b)
    t = np.arange(req["n"] + 1) * req["dt"]
    ref = req["reference"]
    if ref["kind"] == "step":
        r = np.full_like(t, ref["amplitude"])
    elif ref["kind"] == "sine":
        r = ref["amplitude"] * np.sin(2 * np.pi * ref["f_hz"] * t)
    elif ref["kind"] == "table":
        r = np.interp(t, ref["t_s"], ref["r"])
    else:
        raise SystemExit(f"unknown reference kind {ref['kind']}")
    closed = control.feedback(loop, 1)          # T = L/(1+L)
    resp = control.forced_response(closed, T=t, U=r)
    y = np.asarray(resp.outputs).reshape(-1)
    json.dump({"y": y.tolist(), "e": (r - y).tolist()}, sys.stdout)


if __name__ == "__main__":
    main()
