"""Reference gain cross-over and phase margin by python-control (control.margin).

stdin: {"loops": [{"num": [...], "den": [...]}]}; stdout: {"results": [{"wcp", "pm_deg"}]}.
"""
import json
import sys

import control

req = json.load(sys.stdin)
out = []
for loop in req["loops"]:
    sys_ = control.tf(loop["num"], loop["den"])
    gm, pm, wcg, wcp = control.margin(sys_)
    out.append({"wcp": float(wcp), "pm_deg": float(pm)})
json.dump({"results": out}, sys.stdout)
