"""``resetshape hysteresis``: models of measured hysteresis loops (docs/method.md §8).

- :func:`fit`: a Prandtl–Ishlinskii (``"pi"``, invertible) or Bouc–Wen (``"bouc-wen"``)
  model fitted to loops (CSV ``t_s,u_v,y_um``, optional ``range`` column);
- :func:`gain`: the first-harmonic gain and phase lag for inputs ``offset + A·sin(ωt)``
  per amplitude (V), and κ̄ = max/min;
- :func:`steps`: step responses of the CgLp loop with the fitted stage at the actuator;
- :func:`verify`: every designed loop with the stage in it over travels, against the band
  its κ interval promised, and the smallest κ̄ that keeps the promise.

Each returns a :class:`~resetshape.Record` over the JSON the CLI writes (``.to_dict()``).
"""

from __future__ import annotations

import json
import os
from typing import List, Optional, Sequence

from . import _resetshape as _rs
from ._jobs import _DEFAULTS, _problem
from ._problem import PathLike, Problem
from ._records import Record

__all__ = ["fit", "gain", "steps", "verify"]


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
    travels_v: Sequence[float] = tuple(_DEFAULTS["hysteresis_steps"]["travels_v"]),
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


def verify(
    model_json: PathLike,
    problem: Optional[Problem] = None,
    travels_v: Optional[Sequence[float]] = None,
    compensated: bool = False,
    compensator: Optional[PathLike] = None,
    sine_hz: Optional[float] = None,
    recommend: bool = True,
) -> Record:
    """``resetshape verify [CONFIG] --hysteresis MODEL``: the robust linear loop, the CgLp
    and (beside a fixed CgLp) the tuned CgLp of ``problem`` (default :meth:`Problem.p621`),
    each run with the stage ``model_json`` between the electrical and mechanical parts for
    every travel (V; default 0.5, 1, 2, 5, 7.5, 10) with a step and a sine of ``sine_hz``
    (default 100 Hz), against the band of its fixed-κ responses over ``[1, κ̄]``.
    ``compensated``: with a PI inverse in front (of ``compensator``, a PI model, else of the
    stage). ``recommend=False`` skips the search of the smallest κ̄ that keeps the promise.
    The :class:`~resetshape.Record` holds the fields of ``verify --json`` (``cases``,
    ``intervals``, ``all_within_promise``, ``recommended``, …)."""
    p = _problem(problem)
    text = _rs.verify(
        os.fspath(model_json),
        *p._args(),
        None if travels_v is None else [float(t) for t in travels_v],
        bool(compensated),
        None if compensator is None else os.fspath(compensator),
        None if sine_hz is None else float(sine_hz),
        bool(recommend),
    )
    return Record(json.loads(text))
