"""The controller interface.

A controller plugin is a subclass of :class:`Controller` registered under the entry-point
group ``ffntsm.controllers``; the entry point's name is the ``type`` used in configs. It
declares its parameters as a :class:`ControllerParams` model and either

* sets :attr:`Controller.law` to a pure function of a parameter vector and the instant's
  signals, written in ufunc style (:mod:`ffntsm_cli.model.jit`), and implements
  :meth:`Controller.law_params`: :meth:`Controller.control` then evaluates the law on numpy
  arrays, and the engine compiles the same function into a numba kernel
  (:meth:`Controller.kernel`); this is what the built-in controllers do; or
* implements :meth:`Controller.control` itself (vectorised over a batch of states): the engine
  then runs it on the numpy path.

When the theory gives one, it also implements :meth:`Controller.bound`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ffntsm_cli.model.jit import parameter_vector
from ffntsm_cli.model.params import Strict

Source = Literal["paper", "reconstructed", "user"]


class ControllerParams(Strict):
    """Fields every controller entry has; plugins add their gains. ``type`` is added by the
    registry from the entry-point name."""

    label: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    source: Source = "user"
    note: str = ""


@dataclass(frozen=True)
class ControlInput:
    """What a controller sees at one evaluation instant (arrays of shape ``(N,)``).

    Attributes
    ----------
    t : float
        Time, s.
    x1, x2 : ndarray
        Plant states.
    e1, e2 : ndarray
        Tracking errors ``x1 - x1d`` and ``x2 - x1d'`` (eq. (31)).
    x1d, dx1d, ddx1d : float or ndarray
        Reference and its exact derivatives.
    f, b : ndarray
        Nominal drift and input gain of the plant at ``(x1, x2)``.
    """

    t: float
    x1: np.ndarray
    x2: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    x1d: np.ndarray
    dx1d: np.ndarray
    ddx1d: np.ndarray
    f: np.ndarray
    b: np.ndarray


@dataclass(frozen=True)
class ControllerKernel:
    """A controller's law as the engine compiles it.

    Attributes
    ----------
    law : callable
        ``law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b) -> (u, s)``: pure, ufunc style,
        marked with :func:`ffntsm_cli.model.jit.jitable` (and so are the functions it calls). The
        arguments after ``p`` are the fields of :class:`ControlInput`, in order. A controller
        with states appends them: ``(..., z) -> (u, s, dz)`` (:attr:`Controller.state_names`),
        ``(..., z, zd, ts) -> (u, s, dz, zd_next)`` with discrete states
        (:attr:`Controller.discrete_state_names`).
    params : ndarray of float64
        The parameter vector ``p`` (flags such as a switching mode are numbers in it).
    """

    law: Callable
    params: np.ndarray


class Controller:
    """Base class of controller plugins.

    A subclass must

    1. set :attr:`Params` to its pydantic model of the gains (a subclass of
       :class:`ControllerParams`) and :attr:`summary` to one line for ``ffntsm list``;
    2. implement :meth:`surface`, the sliding variable ``s(e1, e2)``;
    3. give its law in one of two ways: set :attr:`law` to a pure function of a parameter
       vector (ufunc style, :mod:`ffntsm_cli.model.jit`) and say what the vector holds, by
       naming the fields of :attr:`params` in its order in :attr:`law_fields` or by
       implementing :meth:`law_params` (for values that are not fields as they stand, such as
       flags), so that the numpy loop and the compiled kernels run the same function (the
       built-ins, see :mod:`ffntsm_cli.model.controllers.proposed`); or override
       :meth:`control` (the engine then runs its numpy path).

    It may override the optional duties, whose defaults here say "none":

    4. :meth:`bound`, the settling-time bound its parameters imply, and
       :meth:`bound_readings`, every reading of it that the fixed-time evidence checks;
    5. :attr:`closed_loop_is_plant`, true when the closed loop is the plant itself
       (``u = 0``), so that the plant's own bound applies;
    6. :attr:`state_names` and :meth:`initial_state`, the controller's own states (an
       integral, a differentiator), which the engine carries per trajectory
       (:func:`ffntsm_cli.engine.parameters.controller_state`); none by default;
    7. :attr:`discrete_state_names` and :meth:`initial_discrete_state`, states updated at
       each control sample (a discrete-time integrator, a counter): the law then has the
       discrete form ``law(p, t, x1, x2, e1, e2, x1d, dx1d, ddx1d, f, b, z, zd, ts) ->
       (u, s, dz, zd_next)``, ``z`` the continuous states (the empty tuple without them) and
       ``dz`` their derivatives, ``zd`` the discrete states, ``ts`` the control period
       (``control.period``, or ``simulation.dt`` without a control section: every step is a
       sample) and ``zd_next`` the discrete states of the next sample, which the engine
       holds until then (:mod:`ffntsm_cli.engine.loop`); none by default, and then the
       law keeps its form without ``zd``, ``ts``.

    Register the class under the ``ffntsm.controllers`` entry point (the built-ins are
    registered the same way, in ffntsm's ``pyproject.toml``).

    Parameters
    ----------
    params : ControllerParams
        Validated parameters (an instance of :attr:`Params` with ``type`` set).
    """

    Params: ClassVar[type[ControllerParams]] = ControllerParams
    #: One line for ``ffntsm list``.
    summary: ClassVar[str] = ""
    #: The pure law (see :class:`ControllerKernel`), as ``staticmethod(fn)``; None for a plugin
    #: that implements :meth:`control` itself.
    law: ClassVar[Callable | None] = None
    #: The fields of :attr:`params` that make the parameter vector of :attr:`law`, in order
    #: (the default :meth:`law_params`); None for a plugin that implements :meth:`law_params`.
    law_fields: ClassVar[tuple[str, ...] | None] = None
    #: True when the closed loop is the plant itself (``u = 0``): the plant's own bound
    #: (:meth:`ffntsm_cli.model.plants.base.Plant.bound`) then applies.
    closed_loop_is_plant: ClassVar[bool] = False
    #: Names of the controller's states ``z`` (empty: a stateless controller).
    state_names: ClassVar[tuple[str, ...]] = ()
    #: Names of the controller's discrete states ``zd``, updated at each control sample
    #: (empty: none; the law then has no ``zd``, ``ts`` arguments).
    discrete_state_names: ClassVar[tuple[str, ...]] = ()

    def __init__(self, params: ControllerParams):
        self.params = params

    @property
    def label(self) -> str:
        """The experiment's label of this controller."""
        return self.params.label

    def surface(self, e1, e2):
        """Sliding variable ``s(e1, e2)``."""
        raise NotImplementedError

    def initial_state(self) -> list[float]:
        """The controller's states at ``t = 0``, one per :attr:`state_names` (none here)."""
        return []

    def initial_discrete_state(self) -> list[float]:
        """The discrete states at the first sample, one per :attr:`discrete_state_names`
        (none here)."""
        return []

    @property
    def carried_state_names(self) -> tuple[str, ...]:
        """Every state the engine carries for this controller: :attr:`state_names`, then
        :attr:`discrete_state_names` (empty for a stateless controller)."""
        return (*self.state_names, *self.discrete_state_names)

    def law_params(self) -> list:
        """The parameter vector of :attr:`law` (made float64, 1-D, by the engine), built from
        :attr:`params`: by default the fields named by :attr:`law_fields`, in that order."""
        if self.law_fields is None:
            raise NotImplementedError
        return [getattr(self.params, name) for name in self.law_fields]

    @cached_property
    def _law_params(self) -> np.ndarray:
        return parameter_vector(self.law_params())

    def kernel(self) -> ControllerKernel | None:
        """The law and its parameter vector for the compiled engine, or None (numpy path)."""
        law = type(self).law
        if law is None:
            return None
        return ControllerKernel(law, self._law_params)

    def control(self, c: ControlInput):
        """Control input and sliding variable at one instant.

        The default evaluates :attr:`law` on the arrays of ``c``.

        Parameters
        ----------
        c : ControlInput
            States, errors, reference derivatives and plant terms.

        Returns
        -------
        (u, s) : tuple of ndarray
        """
        law = type(self).law
        if law is None:
            raise NotImplementedError
        return law(self._law_params, c.t, c.x1, c.x2, c.e1, c.e2, c.x1d, c.dx1d, c.ddx1d,
                   c.f, c.b)

    def bound(self):
        """The settling-time bound implied by the parameters (a
        :class:`ffntsm_cli.model.bounds.Bound`),
        or None when the theory gives none."""
        return None

    def bound_readings(self) -> list:
        """Every reading of the settling-time bound that a measured settling time is checked
        against (the fixed-time evidence): :meth:`bound` first, then any other reading of the
        same result. The default is ``[bound()]``, or ``[]`` without a bound."""
        bound = self.bound()
        return [] if bound is None else [bound]
