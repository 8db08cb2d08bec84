"""Reference for `simulate` on a member of a set of measured plants: the unit step of the
robust linear loop KP·C·P_fit closed with unity feedback, by python-control
(control.step_response of the state-space closed loop).

stdin: {"kp", "pi2": {"fi_hz", "fi2_hz"}, "notch": {"f_hz", "zeta_num", "zeta_den"},
        "poles": [[re, im]], "residues": [[re, im]], "duration_s", "dt_s",
        "sampled_fs_hz": f}                # optional
stdout: {"overshoot_pct"}

P_fit is the member's fitted model in pole-residue form (rad/s): a real pole p with real
residue r is r/(s − p); a complex pole p (im > 0) with residue r stands for the pair,
r/(s − p) + conj(r)/(s − conj(p)). C = PI² · notch written out from the configuration's
values, as in frf_set_margins.py. The overshoot is (max y − 1)·100 over the samples t = k·dt_s.
With "sampled_fs_hz" (the sampled simulator of `verify`): KP·C discretised by
control.sample_system with Tustin (no prewarping), P_fit by ZOH, the discrete closed loop
stepped at t = k/fs (dt_s is then 1/fs).
"""
import json
import math
import sys

import control
import numpy as np

req = json.load(sys.stdin)
s = control.tf("s")
wi = 2 * math.pi * req["pi2"]["fi_hz"]
wi2 = 2 * math.pi * req["pi2"]["fi2_hz"]
n = req["notch"]
wn = 2 * math.pi * n["f_hz"]
c = (1 + wi / s) * (1 + wi2 / s) * (s * s + 2 * n["zeta_num"] * wn * s + wn * wn) / (
    s * s + 2 * n["zeta_den"] * wn * s + wn * wn
)
p = 0
for (pr, pi), (rr, ri) in zip(req["poles"], req["residues"]):
    if pi == 0.0:
        p = p + control.tf([rr], [1.0, -pr])
    else:
        # r/(s − p) + r̄/(s − p̄) = (2 Re r · s − 2 Re(r p̄)) / (s² − 2 Re p · s + |p|²)
        num = [2 * rr, -2 * (rr * pr + ri * pi)]
        den = [1.0, -2 * pr, pr * pr + pi * pi]
        p = p + control.tf(num, den)
fs = req.get("sampled_fs_hz")
if fs is None:
    loop = control.ss(req["kp"] * c) * control.ss(p)
else:
    ts = 1.0 / fs
    loop = control.sample_system(control.ss(req["kp"] * c), ts, method="tustin") * control.sample_system(
        control.ss(p), ts, method="zoh"
    )
closed = control.feedback(loop, 1)
t = np.arange(0.0, req["duration_s"] + 0.5 * req["dt_s"], req["dt_s"])
_, y = control.step_response(closed, t)
print(json.dumps({"overshoot_pct": float((np.max(y) - 1.0) * 100.0)}))
