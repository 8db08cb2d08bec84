"""``resetshape hysteresis``: models of measured hysteresis loops (docs/method.md §8).

- :func:`fit`: a Prandtl–Ishlinskii (``"pi"``, invertible) or Bouc–Wen (``"bouc-wen"``)
  model fitted to loops (CSV ``t_s,u_v,y_um``, optional ``range`` column);
- :func:`gain`: the first-harmonic gain and phase lag for inputs ``offset + A·sin(ωt)``
  per amplitude (V), and κ̄ = max/min;
- :func:`steps`: step responses of the CgLp loop with the fitted stage at the actuator.

Each returns a :class:`~resetshape.Record` over the JSON the CLI writes (``.to_dict()``).
"""

from __future__ import annotations

import json
import os
from typing import List, Optional, Sequence

from . import _resetshape as _rs
from ._jobs import _problem
from ._problem import PathLike, Problem
from ._records import Record

__all__ = ["fit", "gain", "steps"]


def fit(loops_csv: PathLike, model: str = "pi", out_model: Optional[PathLike] = None) -> Record:
    """``resetshape hysteresis fit LOOPS [--model pi|bouc-wen] [--out MODEL.json]``: the fit
    report (RMS and maximum error per loop, in µm and % of range). With ``out_model`` the
    fitted model is written there as JSON (the input of :func:`gain` and :func:`steps`)."""
    text = _rs.hysteresis_fit(
        os.fspath(loops_csv), model, None if out_model is None else os.fspath(out_model)
    )
    return Record(json.loads(text))


def gain(
    model_json: PathLike,
    amplitudes_v: Sequence[float],
    offset_v: float = 0.0,
    compensated: bool = False,
) -> Record:
    """``resetshape hysteresis gain MODEL --amplitudes-v …``: the equivalent first-harmonic
    gain (µm/V) and phase lag per amplitude (V) and κ̄; ``compensated``: with the model's
    own inverse in front."""
    text = _rs.hysteresis_gain(
        os.fspath(model_json), [float(a) for a in amplitudes_v], float(offset_v), bool(compensated)
    )
    return Record(json.loads(text))


def steps(
    model_json: PathLike,
    problem: Optional[Problem] = None,
    travels_v: Sequence[float] = (0.5, 1.0, 2.0, 5.0, 10.0),
    compensated: bool = False,
) -> List[Record]:
    """``resetshape hysteresis steps MODEL [CONFIG]``: the CgLp loop designed from
    ``problem`` (default: :meth:`Problem.p621`; it needs a ``[cglp]`` section) with the
    hysteretic stage at the actuator, stepped over ``travels_v`` (V): one
    :class:`~resetshape.Record` per travel (and compensation), the entries of the CLI's
    JSON list (``travel_v``, ``compensated``, ``kappa_max``, ``metrics``, …)."""
    p = _problem(problem)
    data = json.loads(
        _rs.hysteresis_steps(
            os.fspath(model_json), *p._args(), [float(t) for t in travels_v], bool(compensated)
        )
    )
    return [Record(x) for x in data]
