"""resetshape — robust reset (CgLp) control design for piezo nano-positioners.

Python bindings of the ``resetshape`` tool (Sebghati & HosseinNia, *Robust reset control
design for piezo-actuated nano-positioner in presence of hysteresis nonlinearity*). Every
function runs the same code as the matching CLI command and returns what it writes:

>>> import resetshape
>>> d = resetshape.design(resetshape.Problem.p621())
>>> round(d.cglp.kp, 4), round(d.cglp.fc_hz.nominal)
(0.1645, 269)

- :class:`Problem` — the TOML configuration (:meth:`Problem.p621`,
  :meth:`Problem.from_toml`, :meth:`Problem.from_dict`, :meth:`Problem.with_plant` with
  python-control models or ``(omega_rad_s, response)`` arrays);
- :func:`design` → :class:`Design` (``resetshape design``);
- :func:`analyze` → :class:`Analysis` (``resetshape analyze``);
- :func:`simulate` → :class:`Simulation` (``resetshape simulate``);
- :func:`hosidf` → :class:`Hosidf` (``resetshape hosidf``);
- :func:`export` → :class:`Export` (``resetshape export``);
- :func:`serve` → :class:`Designer` (``resetshape serve``: the designer in the browser);
- :mod:`resetshape.hysteresis` — ``fit``, ``gain``, ``steps``.

Units are in the names: ``*_hz`` Hz, ``omega_rad_s`` rad/s, ``*_deg`` degrees, ``*_s``
seconds. Bad input raises ``ValueError`` (with ``.field`` naming the key when a value is
invalid); long computations release the GIL.
"""

from . import hysteresis
from ._jobs import (
    Analysis,
    Case,
    CglpController,
    Design,
    Export,
    HarmonicsTable,
    Hosidf,
    LoopCurves,
    ProgressCallback,
    Simulation,
    analyze,
    design,
    export,
    hosidf,
    simulate,
)
from ._convert import frf_file
from ._problem import Problem
from ._records import Record
from ._serve import Designer, serve
from ._resetshape import __version__

__all__ = [
    "Analysis",
    "Case",
    "CglpController",
    "Design",
    "Designer",
    "Export",
    "HarmonicsTable",
    "Hosidf",
    "LoopCurves",
    "Problem",
    "ProgressCallback",
    "Record",
    "Simulation",
    "__version__",
    "analyze",
    "design",
    "export",
    "frf_file",
    "hosidf",
    "hysteresis",
    "serve",
    "simulate",
]
