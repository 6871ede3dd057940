"""What the loop carries per trajectory besides the plant's state: the parameter block and the
controller state.

:class:`ParameterBlock` holds one row of parameters per trajectory of a batch: the controller
law's vector ``p`` (:meth:`ffntsm_cli.model.controllers.base.Controller.law_params`) and the
plant terms' vector ``q`` (:meth:`ffntsm_cli.model.plants.base.Plant.kernel_params`). Every
driver reads trajectory ``i``'s parameters from row ``i``: the compiled kernel as tuples of
floats (:func:`ffntsm_cli.engine.drive.drive`), the numpy loop and the adaptive integrator
per group of trajectories that share a row (:meth:`ParameterBlock.groups`: one group for
today's runs, where every row is the plugin's own vector). So a Monte Carlo study can give
each trajectory its own plant. The controller's nominal model (the ``model:`` section of an
experiment) is one more field read the same way: :attr:`ParameterBlock.model`, the rows of
the model's terms, None when the law sees the plant itself (then every driver runs the loop
without a model, :func:`ffntsm_cli.engine.steps.point`). So a study that varies the plant's
rows while the model's stay at their nominal values gives each trajectory its own true plant
under one nominal controller. The experiment's named constants (``parameters:``, read by the
disturbance and the reference) are one more: :attr:`ParameterBlock.expression`, so that a
study of ``parameters.D`` gives each trajectory its own value without a kernel per value.

:func:`controller_state` is the controller's initial state per trajectory, shape ``(N, nz)``
with ``nz = len(controller.state_names)``: zero columns for a stateless controller. The
fixed-step loop carries row ``i`` as the tuple ``z`` down to
:func:`ffntsm_cli.engine.steps.point`, where a stateful law (``law(..., z) -> (u, s, dz)``,
:mod:`ffntsm_cli.model.controllers.super_twisting`) is called, and integrates ``dz`` with the
plant's state (:mod:`ffntsm_cli.engine.loop`). :func:`discrete_state` is the same for the
controller's discrete states (``(N, nd)``), which the loop updates at each control sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ParameterBlock", "constants_of", "controller_state", "discrete_state",
           "numpy_functions", "numpy_terms", "pure"]


def pure(plugin):
    """The plugin's pure form (``kernel()``: a ``ControllerKernel`` or ``PlantKernel``), or None
    for one without (a plugin that implements ``control`` or ``fb`` only)."""
    return plugin.kernel()


def _rows(values, n: int) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 1:
        a = np.broadcast_to(a, (n, a.size))
    return a


@dataclass(frozen=True)
class ParameterBlock:
    """Per-trajectory parameters of a batch: distinct rows and, per trajectory, its row.

    The rows are stored once each (a batch of today's runs has one, whatever its size), so a
    block costs one integer per trajectory beside them.

    Attributes
    ----------
    controller : ndarray, shape (G, len(p))
        Row ``g``: a law's parameter vector (zero columns for a controller without a pure
        law, whose ``control`` keeps its own parameters).
    plant : ndarray, shape (G, len(q))
        Row ``g``: a plant terms' parameter vector (zero columns for a plant without pure
        terms).
    index : ndarray of int64, shape (N,)
        Trajectory ``i`` runs with ``controller[index[i]]`` and ``plant[index[i]]``.
    model : ndarray, shape (G, len(q^)), or None
        Row ``g``: the nominal model's terms' parameter vector, which the law sees in place of
        the plant's (``model[index[i]]``); None when the law sees the plant itself.
    expression : ndarray, shape (G, ne), or None
        Row ``g``: the values of the experiment's named constants (``parameters:``, in their
        order) that the disturbance and the reference read; None without constants.
    """

    controller: np.ndarray
    plant: np.ndarray
    index: np.ndarray
    model: np.ndarray | None = None
    expression: np.ndarray | None = None

    def __post_init__(self):
        c, q = (np.ascontiguousarray(v, dtype=np.float64) for v in (self.controller, self.plant))
        index = np.ascontiguousarray(self.index, dtype=np.int64)
        m = None if self.model is None else np.ascontiguousarray(self.model, dtype=np.float64)
        e = (None if self.expression is None
             else np.ascontiguousarray(self.expression, dtype=np.float64))
        if c.ndim != 2 or q.ndim != 2 or c.shape[0] != q.shape[0] or index.ndim != 1 or any(
                v is not None and (v.ndim != 2 or v.shape[0] != c.shape[0]) for v in (m, e)):
            raise ValueError(f"a parameter block has rows of controller and plant parameters "
                             f"(and of the model's, if any) and one row index per trajectory; "
                             f"got controller {c.shape}, plant {q.shape}, model "
                             f"{None if m is None else m.shape} and index {index.shape}")
        if index.size and (index.min() < 0 or index.max() >= c.shape[0]):
            raise ValueError(f"row indices must lie in [0, {c.shape[0]})")
        for name, v in (("controller", c), ("plant", q), ("index", index), ("model", m),
                        ("expression", e)):
            if v is not None:
                v.setflags(write=False)
            object.__setattr__(self, name, v)

    @classmethod
    def of(cls, controller, plant, n: int, *, controller_rows=None, plant_rows=None,
           model=None, model_rows=None, constants=None,
           constant_rows=None) -> ParameterBlock:
        """The block of a batch of ``n``: every trajectory with the plugins' own vectors, unless
        ``controller_rows`` / ``plant_rows`` / ``model_rows`` (shape ``(n, len)``, or one
        vector for all) say otherwise (equal rows are stored once, in the order of their
        first trajectory). ``model``: the controller's nominal plant, when it is not
        ``plant`` itself (its rows default to its own vector, whatever ``plant_rows`` are);
        None, or ``plant``, for a law that sees the plant. ``constants``: the file's values of
        the named constants (their default rows; None or empty: no constants), and
        ``constant_rows`` their rows (shape ``(n, len(constants))``)."""
        ck, pk = pure(controller), pure(plant)
        own_c = np.empty(0) if ck is None else np.asarray(ck.params, dtype=np.float64)
        own_q = np.empty(0) if pk is None else np.asarray(pk.params, dtype=np.float64)
        own_m = None
        if model is not None and model is not plant:
            mk = pure(model)
            own_m = np.empty(0) if mk is None else np.asarray(mk.params, dtype=np.float64)
        elif model_rows is not None:
            raise ValueError("model parameters given without a model other than the plant")
        own_e = None if constants is None or len(constants) == 0 else np.asarray(
            constants, dtype=np.float64)
        if own_e is None and constant_rows is not None:
            raise ValueError("constant rows given without named constants")
        if (controller_rows is None and plant_rows is None and model_rows is None
                and constant_rows is None):
            return cls(own_c[None, :], own_q[None, :], np.zeros(n, np.int64),
                       None if own_m is None else own_m[None, :],
                       None if own_e is None else own_e[None, :])
        c = _rows(own_c if controller_rows is None else controller_rows, n)
        q = _rows(own_q if plant_rows is None else plant_rows, n)
        parts = [("controller", c, own_c), ("plant", q, own_q)]
        if own_m is not None:
            parts.append(("model", _rows(own_m if model_rows is None else model_rows, n), own_m))
        if own_e is not None:
            parts.append(("constants", _rows(own_e if constant_rows is None else constant_rows,
                                             n), own_e))
        for name, got, own in parts:
            if got.shape != (n, own.size):
                raise ValueError(f"{name} parameters: expected shape ({n}, {own.size}), got "
                                 f"{got.shape}")
        both = np.concatenate([got for _, got, _ in parts], axis=1)
        rows, first, inverse = np.unique(both, axis=0, return_index=True, return_inverse=True)
        order = np.argsort(first)
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size)
        rows = rows[order]
        nc, nq = own_c.size, own_q.size
        nm = 0 if own_m is None else own_m.size
        return cls(rows[:, :nc], rows[:, nc:nc + nq], rank[inverse.ravel()],
                   None if own_m is None else rows[:, nc + nq:nc + nq + nm],
                   None if own_e is None else rows[:, nc + nq + nm:])

    @property
    def n(self) -> int:
        """The number of trajectories."""
        return self.index.size

    @property
    def mismatch(self) -> bool:
        """True when the law sees a nominal model other than the plant (:attr:`model`)."""
        return self.model is not None

    def row(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(p, q)`` of trajectory ``i``."""
        g = self.index[i]
        return self.controller[g], self.plant[g]

    def model_row(self, i: int) -> np.ndarray:
        """The model's vector ``q^`` of trajectory ``i`` (empty without a model)."""
        return np.empty(0) if self.model is None else self.model[self.index[i]]

    def model_rows(self) -> np.ndarray:
        """The model's rows, ``(G, 0)`` without a model (what the kernel reads)."""
        return np.zeros((self.controller.shape[0], 0)) if self.model is None else self.model

    def constant_row(self, i: int) -> tuple[float, ...]:
        """The named constants' values of trajectory ``i`` (empty without constants)."""
        return () if self.expression is None else tuple(
            float(v) for v in self.expression[self.index[i]])

    def constant_rows(self) -> np.ndarray:
        """The constants' rows, ``(G, 0)`` without constants (what the kernel reads)."""
        return (np.zeros((self.controller.shape[0], 0)) if self.expression is None
                else self.expression)

    def take(self, idx) -> ParameterBlock:
        """The block of the trajectories ``idx``."""
        return ParameterBlock(self.controller, self.plant, self.index[idx], self.model,
                              self.expression)

    def groups(self) -> list[np.ndarray]:
        """The trajectories that share a row, as index arrays, by row: ``[arange(N)]`` when
        they all have the same."""
        used = np.unique(self.index)
        if used.size <= 1:
            return [np.arange(self.n)]
        order = np.argsort(self.index, kind="stable")
        counts = np.bincount(self.index)[used]
        return np.split(order, np.cumsum(counts)[:-1])


def controller_state(controller, n: int) -> np.ndarray:
    """The controller's initial state per trajectory, shape ``(n, nz)`` (``nz = 0`` for a
    stateless controller): :meth:`~ffntsm_cli.model.controllers.base.Controller.initial_state`
    on every row. A stateful controller needs a pure law (:attr:`Controller.law
    <ffntsm_cli.model.controllers.base.Controller.law>`, taking and returning the state):
    :meth:`~ffntsm_cli.model.controllers.base.Controller.control` has no state to give."""
    names = controller.state_names
    if names and pure(controller) is None:
        raise ValueError(f"controller '{controller.label}' carries a state {names} but has no "
                         f"pure law (kernel()): the engine calls law(..., z) -> (u, s, dz)")
    z0 = np.asarray(controller.initial_state() if names else [], dtype=np.float64).ravel()
    if z0.size != len(names):
        raise ValueError(f"controller '{controller.label}': initial_state() has {z0.size} "
                         f"values for the states {names}")
    return np.ascontiguousarray(np.broadcast_to(z0, (n, z0.size)))


def discrete_state(controller, n: int) -> np.ndarray:
    """The controller's initial discrete state per trajectory, shape ``(n, nd)``
    (``nd = len(controller.discrete_state_names)``, 0 without discrete states):
    :meth:`~ffntsm_cli.model.controllers.base.Controller.initial_discrete_state` on every row.
    Discrete states need a pure law (``law(..., z, zd, ts) -> (u, s, dz, zn)``) whose
    names do not repeat those of the continuous states."""
    names = tuple(controller.discrete_state_names)
    if names and pure(controller) is None:
        raise ValueError(f"controller '{controller.label}' carries discrete states {names} but "
                         f"has no pure law (kernel()): the engine calls law(..., z, zd, ts) -> "
                         f"(u, s, dz, zn)")
    clash = set(names) & set(controller.state_names)
    if clash or len(set(names)) != len(names):
        raise ValueError(f"controller '{controller.label}': the discrete states {names} must "
                         f"have distinct names, none of the states {controller.state_names}")
    zd0 = np.asarray(controller.initial_discrete_state() if names else [],
                     dtype=np.float64).ravel()
    if zd0.size != len(names):
        raise ValueError(f"controller '{controller.label}': initial_discrete_state() has "
                         f"{zd0.size} values for the {len(names)} discrete states {names}")
    return np.ascontiguousarray(np.broadcast_to(zd0, (n, zd0.size)))


def numpy_functions(controller, plant):
    """The ``law``, ``terms`` and ``valid`` of :mod:`ffntsm_cli.engine.steps` on arrays, reading
    the parameters ``p``, ``q`` they are given (a row of a :class:`ParameterBlock`).

    The pure functions are called as the plugin's own methods call them
    (:meth:`~ffntsm_cli.model.controllers.base.Controller.control`,
    :meth:`~ffntsm_cli.model.plants.base.Plant.fb`, ``rate``, ``valid``) with the block's
    vector in place of the plugin's; a plugin without a pure form is called through its
    methods, with its own parameters (its block has no columns).
    """
    from ffntsm_cli.model.controllers.base import ControlInput

    ck, pk = pure(controller), pure(plant)

    def law(p, *signals):
        if ck is None:
            return controller.control(ControlInput(*signals))
        return ck.law(p, *signals)

    terms = numpy_terms(plant)

    def valid(q, y1, y2):
        inside = plant.valid(y1, y2) if pk is None else pk.valid(q, y1, y2)
        return np.asarray(inside, dtype=bool)

    return law, terms, valid


def numpy_terms(plant):
    """The ``terms(q, t, y1, y2) -> (f, b)`` of :mod:`ffntsm_cli.engine.steps` on arrays for
    ``plant`` (the true plant's, or a nominal model's), reading the vector ``q`` it is given:
    the pure terms as :meth:`~ffntsm_cli.model.plants.base.Plant.fb` (``rate``) calls them,
    or those methods, with the plant's own parameters, for a plant without a pure form."""
    pk, first_order = pure(plant), plant.first_order

    def terms(q, t, y1, y2):
        if pk is None:
            return plant.rate(t, y1) if first_order else plant.fb(y1, y2)
        return pk.terms(q, t, y1, y1) if first_order else pk.terms(q, 0.0, y1, y2)

    return terms


def constants_of(reference, disturbance) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """The named constants of the signals: ``(names, the file's values)`` of the disturbance,
    else of the reference (empty for plain callables).

    Raises
    ------
    ValueError
        When both have constants and they differ.
    """
    got = [(tuple(getattr(x, "names", ())), tuple(getattr(x, "values", ())))
           for x in (disturbance, reference)]
    with_names = [g for g in got if g[0]]
    if len({g for g in with_names}) > 1:
        raise ValueError(f"the reference and the disturbance have different named constants: "
                         f"{with_names[1]} and {with_names[0]}")
    return with_names[0] if with_names else ((), ())
