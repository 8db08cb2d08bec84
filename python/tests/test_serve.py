"""``resetshape.serve``: the designer started from Python answers as ``resetshape serve``
does (token rule, the key numbers), and ``shutdown()`` frees the port.

Reference: the key numbers the server's update job shows against :func:`resetshape.design`
of the same problem (the design job, called directly), printed with the digits
``resetshape design`` prints; the token rule against the statuses issue 31 names."""

from __future__ import annotations

import json
import socket
import urllib.error
import urllib.parse
import urllib.request

import pytest

import resetshape


def _post(base: str, token: str, path: str, body: dict) -> dict:
    req = urllib.request.Request(
        base + path,
        data=json.dumps(body).encode(),
        headers={"X-Resetshape-Token": token, "Content-Type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=120) as r:
        return json.loads(r.read())


def test_serve_shows_the_design_jobs_numbers_and_shuts_down():
    problem = resetshape.Problem.p621()
    with resetshape.serve(problem) as d:
        assert d.running
        url = urllib.parse.urlsplit(d.url)
        assert (url.scheme, url.hostname) == ("http", "127.0.0.1")
        token = urllib.parse.parse_qs(url.query)["token"][0]
        assert len(token) == 32
        base = f"http://127.0.0.1:{url.port}"
        # Without the token: refused (401 or 403).
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(base + "/api/start", timeout=30)
        assert e.value.code in (401, 403)
        req = urllib.request.Request(base + "/api/start", headers={"X-Resetshape-Token": token})
        with urllib.request.urlopen(req, timeout=120) as r:
            start = json.loads(r.read())
        update = _post(
            base, token, "/api/update", {"toml": start["toml"], "generation": 1, "stage": "fast"}
        )
        shown = {n["id"]: n["value"] for n in update["numbers"]}
        ref = resetshape.design(problem, tuned_comparison=False)
        assert shown["cglp.fc1_hz"] == f"{ref.cglp.fc_hz.nominal:.2f}"
        assert shown["cglp.kp"] == f"{ref.cglp.kp:.5f}"
        port = url.port
    assert not d.running
    d.shutdown()  # a second call does nothing
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=5).close()


def test_serve_refuses_a_non_problem():
    with pytest.raises(TypeError):
        resetshape.serve("p621")  # type: ignore[arg-type]
