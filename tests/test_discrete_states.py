"""Controllers with discrete states, updated at each control sample (issue 12, "Controllers
with state").

A controller declares ``discrete_state_names`` and ``initial_discrete_state()``; its law
``law(p, t, ..., f, b, z, zd, ts) -> (u, s, dz, zd_next)`` returns the discrete state of the
next sample, which the engine holds until then (:mod:`ffntsm_cli.engine.loop`). Checked here
against the definition, not against the engine's own numbers:

* a counter ``n_{k+1} = n_k + 1`` reads ``n = k`` at sample ``k``: every step without a
  control period; with a period of ``p`` steps it is constant over each period and steps up
  by one at the multiples of ``p`` (a continuous state beside it integrates ``w' = 1``);
* a discrete integrator ``I_{k+1} = I_k + T e1_k`` is the Riemann sum of the sampled ``e1``
  read back from the record (the same floats, summed in the same order);
* the compiled kernel and the numpy loop agree (1e-12 relative);
* ``super_twisting_discrete`` (``v_{k+1} = v_k - T k2 sign(s_k)``) is the engine's sampled
  ``super_twisting``: bit for bit when every step is a sample, to 1e-12 with a period of
  several steps (where the engine adds ``dt v'`` ``p`` times and the discrete law ``T v'``
  once);
* a kernel's name hashes the modules of the functions a law calls (a discrete law built on
  the continuous super-twisting's), not only the law's own;
* bad input (a discrete state count that does not match ``initial_discrete_state()``, a
  discrete state on the adaptive integrator): one line naming the field.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest
import yaml

from ffntsm_cli.config import load_experiment
from ffntsm_cli.config.models import experiment_model
from ffntsm_cli.engine.options import SimulationOptions
from ffntsm_cli.engine.parameters import discrete_state
from ffntsm_cli.engine.simulate import simulate
from ffntsm_cli.model import registry
from ffntsm_cli.model.controllers.base import Controller, ControllerParams
from ffntsm_cli.model.controllers.super_twisting import super_twisting_law
from ffntsm_cli.model.errors import ConfigError, FfntsmError
from ffntsm_cli.model.jit import jitable
from ffntsm_cli.model.signals import Disturbance
from tests.conftest import CONFIGS, one_config_error, write
from tests.test_kernels import DI, SIN_REF, ZERO_D, ZERO_REF, controller

DT = 1e-3
X0 = [[1.0, 0.0], [-0.5, 0.3]]


@jitable
def counter_law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b, z, zd, ts):
    """A linear law ``u = -(f - x1d'' + k1 e1 + k2 e2)/b``, a continuous state ``w' = 1`` and
    two discrete states: the counter ``n_{k+1} = n_k + 1`` and the integral
    ``I_{k+1} = I_k + ts e1_k``."""
    u = -(f - ddx1d + p[0] * e1 + p[1] * e2) / b
    return u, e2 + e1, (1.0 + 0.0 * e1,), (zd[0] + 1.0, zd[1] + ts * e1)


class CounterParams(ControllerParams):
    k1: float = 4.0
    k2: float = 4.0


class Counter(Controller):
    """The plugin of :func:`counter_law`."""

    Params = CounterParams
    summary = "test: a counter and a discrete integrator of e1"
    law = staticmethod(counter_law)
    law_fields = ("k1", "k2")
    state_names: ClassVar[tuple[str, ...]] = ("w",)
    discrete_state_names: ClassVar[tuple[str, ...]] = ("n", "I")

    def initial_state(self):
        return [0.0]

    def initial_discrete_state(self):
        return [0.0, 0.0]

    def surface(self, e1, e2):
        return e2 + e1


class BadCount(Counter):
    """Two discrete states declared, three initial values."""

    def initial_discrete_state(self):
        return [0.0, 0.0, 0.0]


COUNTER = Counter(CounterParams(label="counter"))


#: The disturbance of these runs: any one serves the properties below (discrete states on the
#: sample clock, the two engines alike, the sampled super-twisting); this one, that of the
#: chattering-columns tests, lets the continuous super-twisting on the double integrator share
#: their two kernels (ideal and sampled) instead of compiling two more (issue 15).
DIST = Disturbance("0.5*sin(2*t)")


def _run(ctrl, engine, p=1, t_final=1.0, **kw):
    o = SimulationOptions(dt=DT, t_final=t_final, engine=engine, control_steps=p, **kw)
    return simulate(DI, ctrl, SIN_REF, DIST, X0, o)


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
@pytest.mark.parametrize("p", [1, 4])
def test_a_counter_reads_k_at_sample_k(engine, p):
    tr = _run(COUNTER, engine, p)
    assert tr.info["engine"] == engine
    n = tr.state["n"]
    steps = np.arange(n.shape[0])
    np.testing.assert_array_equal(n, np.broadcast_to((steps // p)[:, None], n.shape))
    if p > 1:  # constant over each period, one step up at the multiples of p
        jumps = np.flatnonzero(np.diff(n[:, 0])) + 1
        np.testing.assert_array_equal(jumps, np.arange(p, n.shape[0], p))
    # the continuous state beside it is integrated as before: w' = 1 held, so w = t
    np.testing.assert_allclose(tr.state["w"], np.broadcast_to(tr.t[:, None], n.shape),
                               rtol=0, atol=1e-12)
    if p > 1:  # the applied input's row is after both kinds of state
        np.testing.assert_array_equal(tr.u_applied, tr.u)


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
@pytest.mark.parametrize("p", [1, 3])
def test_a_discrete_integrator_is_the_riemann_sum_of_the_sampled_error(engine, p):
    tr = _run(COUNTER, engine, p)
    T = p * DT
    e1 = tr.e1[::p]  # e1 at the samples (the true state: no sensor)
    riemann = np.zeros_like(e1)
    for m in range(1, e1.shape[0]):
        riemann[m] = riemann[m - 1] + T * e1[m - 1]
    got = tr.state["I"][::p]
    if engine == "numpy":
        np.testing.assert_array_equal(got, riemann)  # the same floats, in the same order
    else:
        np.testing.assert_allclose(got, riemann, rtol=1e-12, atol=1e-15)
    held = tr.state["I"]  # held between the samples
    for r in range(1, p):
        np.testing.assert_array_equal(held[r::p], held[0::p][:held[r::p].shape[0]])
    assert np.max(np.abs(riemann)) > 1e-2  # the test would pass trivially otherwise


def _close(a, b, rtol=1e-12):
    scale = np.max(np.abs(a))
    assert scale > 0
    assert np.max(np.abs(a - b)) <= rtol * scale, np.max(np.abs(a - b)) / scale


@pytest.mark.parametrize("p", [1, 5])
def test_kernel_and_numpy_agree(p):
    for ctrl in (COUNTER, controller("super_twisting_discrete", label="sd")):
        a, b = _run(ctrl, "numpy", p, 2.0), _run(ctrl, "kernel", p, 2.0)
        for name in ("x1", "x2", "e1", "e2", "s", "u"):
            _close(getattr(a, name), getattr(b, name))
        assert a.state.keys() == b.state.keys()
        for name in a.state:
            _close(a.state[name], b.state[name])


@pytest.mark.parametrize("engine", ["numpy", "kernel"])
@pytest.mark.parametrize("p", [1, 5])
def test_the_discrete_super_twisting_is_the_sampled_super_twisting(engine, p):
    st = _run(controller("super_twisting", label="st"), engine, p, 3.0)
    sd = _run(controller("super_twisting_discrete", label="sd"), engine, p, 3.0)
    assert set(sd.state) == {"v"}
    for name in ("x1", "x2", "e1", "e2", "s", "u"):
        if p == 1:  # the same operations: v + dt (-k2 sign(s))
            np.testing.assert_array_equal(getattr(sd, name), getattr(st, name))
        else:
            _close(getattr(st, name), getattr(sd, name))
    # v at the samples (super_twisting's v goes on integrating between them)
    _close(st.state["v"][::p], sd.state["v"][::p])
    v = sd.state["v"][:, 0]
    steps = np.diff(v[::p])  # each sample adds -T k2 sign(s_k), k2 = 10 (the default)
    assert np.allclose(np.abs(steps), p * DT * 10.0, rtol=1e-9)
    assert np.all(np.diff(v)[np.arange(v.size - 1) % p != p - 1] == 0.0)  # held in between


def test_the_discrete_super_twisting_reaches_the_surface_without_disturbance():
    """Sampled with T = 1 ms, the discrete law keeps |s| within a small multiple of T after
    the reaching phase (Levant's O(T^2) accuracy, checked loosely: |s| < 1e-3)."""
    o = SimulationOptions(dt=DT, t_final=4.0, engine="numpy")
    tr = simulate(DI, controller("super_twisting_discrete", label="sd"), ZERO_REF, ZERO_D,
                  [1.0, 0.0], o)
    s = np.abs(tr.s[:, 0])
    assert s[0] > 1.0 and np.max(s[tr.t > 2.0]) < 1e-3


def test_bad_input_a_discrete_state_count_that_does_not_match(tmp_path, monkeypatch):
    bad = BadCount(CounterParams(label="bad"))
    with pytest.raises(ValueError, match=r"initial_discrete_state\(\) has 3 values for the 2"):
        discrete_state(bad, 2)
    with pytest.raises(ValueError, match="initial_discrete_state"):
        _run(bad, "numpy")
    monkeypatch.setitem(registry.plugins(registry.CONTROLLERS), "bad_count", BadCount)
    experiment_model.cache_clear()
    registry.config_model.cache_clear()
    try:
        data = yaml.safe_load((CONFIGS / "double_integrator.yaml").read_text())
        data["controllers"] = [{"type": "bad_count", "label": "bad"}]
        line = one_config_error(write(tmp_path, yaml.safe_dump(data, sort_keys=False)))
    finally:
        monkeypatch.undo()
        experiment_model.cache_clear()
        registry.config_model.cache_clear()
    assert "controllers" in line and "3 values for the 2 discrete states" in line, line


def test_the_adaptive_integrator_refuses_discrete_states(tmp_path):
    sd = controller("super_twisting_discrete", label="sd")
    o = SimulationOptions(dt=1e-2, t_final=1.0, method="adaptive")
    with pytest.raises(FfntsmError, match="carries a state"):
        simulate(DI, sd, ZERO_REF, ZERO_D, [1.0, 0.0], o)
    data = yaml.safe_load((CONFIGS / "double_integrator.yaml").read_text())
    data["controllers"] = [{"type": "super_twisting_discrete", "label": "sd"}]
    data["simulation"] = {**data.get("simulation", {}), "integrator": "adaptive"}
    path = write(tmp_path, yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    lines = info.value.lines
    assert len(lines) == 1 and "simulation.integrator" in lines[0], lines
    assert "('v',): it runs on rk4 or euler, not adaptive" in lines[0], lines


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_the_discrete_states_stay_on_the_sample_clock_under_any_scheme(method):
    """Every step is a sample on the other schemes too (Euler; RK4 with the law re-evaluated
    at the inner stages, where ``zd`` is held): the counter reads ``k``, the integral is the
    Riemann sum, and the two engines agree."""
    update = "continuous" if method == "rk4" else "sampled"
    runs = [_run(COUNTER, engine, 1, method=method, control_update=update)
            for engine in ("numpy", "kernel")]
    for tr in runs:
        n = tr.state["n"][:, 0]
        np.testing.assert_array_equal(n, np.arange(n.size))
        e1 = tr.e1[:, 0]
        riemann = np.concatenate([[0.0], np.cumsum(DT * e1[:-1])])
        np.testing.assert_allclose(tr.state["I"][:, 0], riemann, rtol=1e-12, atol=1e-15)
    for name in ("x1", "u", "s"):
        _close(getattr(runs[0], name), getattr(runs[1], name))
    _close(runs[0].state["I"], runs[1].state["I"])


@jitable
def delegating_law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b, z, zd, ts):
    """A discrete law built on a helper of another module (the continuous super-twisting)."""
    u, s, dz = super_twisting_law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b, zd)
    return u, s, (), (zd[0] + ts * dz[0],)


def test_a_kernel_name_hashes_the_modules_of_the_functions_a_law_calls():
    from ffntsm_cli.engine import kernels

    pk = DI.kernel()
    hashed = kernels.source_modules(delegating_law, pk.terms, pk.valid)
    assert __name__ in hashed  # the law's own module
    assert "ffntsm_cli.model.controllers.super_twisting" in hashed  # the helper's, one call away
    assert "ffntsm_cli.model.elementary" in hashed  # and what the helper calls (sig)
    own = kernels.source_modules(counter_law, pk.terms, pk.valid)
    assert "ffntsm_cli.model.controllers.super_twisting" not in own
