"""Bad input raises Python exceptions naming the field; nothing crashes the interpreter."""

import threading
import time

import pytest

import resetshape
from resetshape import _resetshape


def p621_dict():
    return resetshape.Problem.p621().to_dict()


def test_an_invalid_value_raises_value_error_naming_the_field():
    d = p621_dict()
    d["linear"][0]["fi_hz"] = -300.0
    with pytest.raises(ValueError) as e:
        resetshape.Problem.from_dict(d)
    assert e.value.field == "linear[0].fi_hz"
    assert "linear[0].fi_hz" in str(e.value)


@pytest.mark.parametrize(
    "edit, text",
    [
        (lambda d: d["uncertainty"].update(kappa_max=0.5), "uncertainty"),
        (lambda d: d["requirements"].update(pm_min_deg=80.0), "pm"),
        (lambda d: d["cglp"].update(gamma=1.5), "cglp.gamma"),
        (lambda d: d["plant"].update(ke="ten"), "plant.ke"),
        (lambda d: d["plant"].update(unknown_key=1.0), "unknown_key"),
        (lambda d: d.pop("requirements"), "requirements"),
    ],
)
def test_bad_configurations_raise_value_error(edit, text):
    d = p621_dict()
    edit(d)
    with pytest.raises(ValueError, match=text):
        resetshape.Problem.from_dict(d)


def test_bad_toml_text_and_missing_files():
    with pytest.raises(ValueError):
        resetshape.Problem.from_toml("[plant\nkind = 1")
    with pytest.raises(FileNotFoundError):
        resetshape.Problem.from_toml("no-such-file.toml")
    d = p621_dict()
    d["plant"] = {"kind": "frf", "csv": "/no/such/plant.csv"}
    with pytest.raises((ValueError, OSError)):
        resetshape.Problem.from_dict(d)


def test_bad_job_arguments_raise_value_error_naming_the_argument():
    with pytest.raises(ValueError) as e:
        resetshape.hosidf(324.0, 2.0)
    assert e.value.field == "gamma"
    with pytest.raises(ValueError) as e:
        resetshape.hosidf(element="nope")
    assert e.value.field == "element"
    with pytest.raises(ValueError) as e:
        resetshape.simulate(fs_hz=-1.0)
    assert e.value.field == "fs_hz"
    with pytest.raises(ValueError) as e:
        resetshape.analyze(points=1)
    assert e.value.field == "points"
    with pytest.raises(ValueError) as e:
        resetshape.export(None, "/tmp/never-written", 20000.0, controller="pid")
    assert e.value.field == "controller"
    with pytest.raises(ValueError) as e:
        resetshape.export(None, "/tmp/never-written", -5.0)
    assert e.value.field == "fs_hz"
    with pytest.raises(TypeError):
        resetshape.design("p621")


def test_the_same_bad_value_is_named_as_a_key_and_as_a_keyword():
    # The sampling rate 1e12 Hz, above the bound of 1e7 Hz: in the configuration it is
    # the key `simulation.fs_hz`, as an argument of `simulate` the keyword `fs_hz` (the
    # command line names it `--fs-hz`, tests/it/cli.rs).
    d = p621_dict()
    d.setdefault("simulation", {})["fs_hz"] = 1e12
    with pytest.raises(ValueError) as e:
        resetshape.Problem.from_dict(d)
    assert e.value.field == "simulation.fs_hz"
    assert "`simulation.fs_hz`" in str(e.value)
    with pytest.raises(ValueError) as e:
        resetshape.simulate(fs_hz=1e12)
    assert e.value.field == "fs_hz"
    assert "`fs_hz`" in str(e.value) and "--fs-hz" not in str(e.value)


def test_a_design_without_a_phase_band_is_a_value_error():
    d = p621_dict()
    d["requirements"] = {"pm_min_deg": 89.0, "pm_max_deg": 89.5}
    with pytest.raises(ValueError):
        resetshape.design(resetshape.Problem.from_dict(d))


def test_a_rust_panic_becomes_runtime_error():
    with pytest.raises(RuntimeError, match="internal error"):
        _resetshape._panic_for_tests()
    # The interpreter is still fine.
    assert resetshape.hosidf(points=3).f_hz.shape == (3,)


def test_an_exception_in_the_progress_callback_propagates():
    def cb(stage, done, total):
        raise KeyError("stop")

    with pytest.raises(KeyError):
        resetshape.design(resetshape.Problem.p621_tuned(), progress=cb)


def test_the_gil_is_released_during_a_design():
    ticks = []
    done = threading.Event()

    def run():
        resetshape.design(resetshape.Problem.p621(), tuned_comparison=False)
        done.set()

    t = threading.Thread(target=run)
    t.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
        time.sleep(0.005)
    t.join()
    # Python code ran in this thread while the design was computed.
    assert len(ticks) > 5
