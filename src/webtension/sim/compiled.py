"""A line compiled for the kernels: flat tables, operating point, and the names of everything.

>>> from webtension.sim import load_line
>>> plant = load_line("osu").compile()
>>> plant.state_names[0]
'span1.elastic_tension_N'
>>> dx, aux = plant.rhs(0.0, plant.x0, plant.u0)
>>> round(float(aux[plant.aux_index("span6.tension_N")]), 6)
36.5
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from webtension.core.types import FloatArray
from webtension.errors import ParameterError
from webtension.sim import physics as ph
from webtension.sim.loop import evaluate_rhs

__all__ = ["CompiledLine"]


@dataclass(frozen=True)
class CompiledLine:
    """A line as flat tables for the compiled kernels, with the names of everything.

    Parameters
    ----------
    tables : LineTables
        ``(ie, pe, isp, psp, ilc, plc, g)``: the integer/float tables of elements, spans,
        load cells and the whole line (layouts: constants of :mod:`webtension.sim.physics`).
    x0 : ndarray
        Operating point (steady state at the line's speed and tensions).
    u0 : ndarray
        Inputs at the operating point (all zero).
    state_names : tuple of str
        Name of each state, with its unit (``"span1.elastic_tension_N"``, ...).
    input_names : tuple of str
        Name of each input (``"<dancer>.velocity_cmd_m_s"``, ``"<roller>.speed_trim_m_s"``).
    aux_names : tuple of str
        Names of the auxiliary outputs the kernel fills (tensions, speeds, lengths...).
    state_owner : tuple of str
        Element, span or load cell each state belongs to.
    element_names, span_names, load_cell_names : tuple of str
        Names in path order.
    dancer_elements : tuple of int
        Indices of the dancer elements.
    """

    tables: ph.LineTables
    x0: FloatArray
    u0: FloatArray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    aux_names: tuple[str, ...]
    state_owner: tuple[str, ...]
    element_names: tuple[str, ...]
    span_names: tuple[str, ...]
    load_cell_names: tuple[str, ...]
    dancer_elements: tuple[int, ...]

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.x0.shape[0])

    @property
    def n_aux(self) -> int:
        """Length of the auxiliary output vector."""
        return len(self.aux_names)

    def rhs(self, t: float, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Continuous right-hand side: ``(dx/dt, aux)`` at time ``t``, state ``x``, input ``u``.

        Parameters
        ----------
        t : float
            Time, s.
        x : ndarray
            State, laid out as :attr:`state_names`.
        u : ndarray
            Input, laid out as :attr:`input_names`.
        """
        return evaluate_rhs(t, np.asarray(x, dtype=float), np.asarray(u, dtype=float),
                            self.tables)

    def without_dancer_friction(self) -> CompiledLine:
        """The line with the dancers' stick-slip friction replaced by its describing function,
        for Jacobians, linear models and equilibria.

        A dancer at rest under Coulomb friction has no small-signal slope (stuck inside the
        breakaway force, a constant force beyond it; a finite difference across ``v = 0``
        would read the jump ``2 F_c`` as a damper ``F_c / h``). Oscillating with velocity
        amplitude V it dissipates what a damper ``4 F_k / (pi V)`` does (the describing
        function), so the linear models use that damper, V being the dancer's
        ``linear_velocity`` (default 4/π mm/s: ``F_k / (1 mm/s)``, the damping the old tanh
        smoothing had at rest, so linear models and the designs made on them keep their
        numbers). Bearing friction stays: rollers turn, where the Coulomb torque is a
        constant drag.

        Returns
        -------
        CompiledLine
            A copy whose dancers carry a damper instead of Coulomb friction (this one when
            none has Coulomb friction).

        Examples
        --------
        >>> from webtension.sim import load_line
        >>> plant = load_line("fife").compile()
        >>> from webtension.sim import physics as ph
        >>> bool((plant.without_dancer_friction().tables.ie[:, ph.IE_STICK_V] >= 0).any())
        False
        """
        tab = self.tables
        if not (tab.ie[:, ph.IE_STICK_V] >= 0).any():
            return self
        ie2 = tab.ie.copy()
        pe2 = tab.pe.copy()
        stick = ie2[:, ph.IE_STICK_V] >= 0
        # its describing function at the velocity amplitude V: a damper 4 F_k / (pi V)
        pe2[stick, ph.PE_BD] += 4.0 * pe2[stick, ph.PE_FCOUL] / (math.pi * pe2[stick, ph.PE_VLIN])
        ie2[:, ph.IE_STICK_V] = -1
        pe2[:, ph.PE_FCOUL] = 0.0
        pe2[:, ph.PE_FSTAT] = 0.0
        g2 = tab.g.copy()
        g2[ph.G_STICK] = float((ie2[:, ph.IE_STICK_W] >= 0).any())
        return replace(self, tables=tab._replace(ie=ie2, pe=pe2, g=g2))

    def derivative(self) -> Callable[[float, FloatArray, FloatArray], FloatArray]:
        """``f(t, x, u) -> dx/dt`` for linearization and ``scipy.integrate.solve_ivp``."""

        def f(t: float, x: FloatArray, u: FloatArray) -> FloatArray:
            return self.rhs(t, x, u)[0]

        return f

    def steady_state(self, x0: FloatArray | None = None, u: FloatArray | None = None, *,
                     tol: float = 1e-10) -> FloatArray:
        """An equilibrium near ``x0`` (default :attr:`x0`): ``dx/dt = 0`` for every state but
        the angles of out-of-round rollers and the radii of rolls (which move by design), with
        every roller round (the runout is a disturbance, not part of the equilibrium).

        Useful for linearizing a line with bearing friction, whose operating point ``x0``
        (uniform tension) is not exactly at rest. Solved by least squares (the web mass of an
        endless loop is conserved: the solution nearest ``x0`` is returned).

        Parameters
        ----------
        x0 : ndarray, optional
            Starting point.
        u : ndarray, optional
            Inputs (default zero).
        tol : float
            Tolerance on the scaled residual.

        Returns
        -------
        ndarray
            The equilibrium state.

        Examples
        --------
        The Fife rewind's bearing friction (1e-4 N m s at 25 rad/s, R = 0.06 m) needs the last
        span B ω / R = 0.042 N below the clutch's 66.7 N:

        >>> from webtension.sim import load_line
        >>> plant = load_line("fife").compile()
        >>> x = plant.steady_state()
        >>> k = plant.index("span18.elastic_tension_N")
        >>> round(float(x[k] - plant.x0[k]), 3)
        -0.042
        """
        from scipy.optimize import least_squares

        start = self.x0 if x0 is None else np.asarray(x0, dtype=float)
        uu = self.u0 if u is None else np.asarray(u, dtype=float)
        free = np.array([i for i, n in enumerate(self.state_names)
                         if not n.endswith(("angle_rad", "radius_m", "splice_front_m",
                                            "slip_m"))])
        scale = np.maximum(np.abs(start[free]), 1e-3)

        tab = self.without_dancer_friction().tables
        pe_round = tab.pe.copy()  # the equilibrium of the line with round rollers
        for h in range(ph.N_HARM_MAX):
            pe_round[:, ph.PE_HARM + 3 * h + 1] = 0.0
        for h in range(ph.N_RIPPLE_MAX):  # and no ripple, drift or noise
            pe_round[:, ph.PE_RIPPLE + 3 * h + 1] = 0.0
        pe_round[:, ph.PE_DRIFT] = 0.0
        psp_quiet = tab.psp.copy()
        psp_quiet[:, ph.PS_NOISE] = 0.0
        g_quiet = tab.g.copy()
        g_quiet[ph.G_NOISE] = g_quiet[ph.G_DRIVE_DIST] = 0.0
        tables = tab._replace(pe=pe_round, psp=psp_quiet, g=g_quiet)

        def residual(z: FloatArray) -> FloatArray:
            x = start.copy()
            x[free] = z * scale
            return evaluate_rhs(0.0, x, uu, tables)[0][free] / scale

        sol = least_squares(residual, start[free] / scale, xtol=tol, ftol=tol, gtol=tol,
                            method="trf")
        out = start.copy()
        out[free] = sol.x * scale
        return out

    def index(self, name: str) -> int:
        """Index of a state by name.

        Parameters
        ----------
        name : str
            A name of :attr:`state_names`.
        """
        try:
            return self.state_names.index(name)
        except ValueError:
            raise ParameterError("state", name, f"one of {list(self.state_names)}") from None

    def input_index(self, name: str) -> int:
        """Index of an input by name.

        Parameters
        ----------
        name : str
            A name of :attr:`input_names`.
        """
        try:
            return self.input_names.index(name)
        except ValueError:
            raise ParameterError("input", name, f"one of {list(self.input_names)}") from None

    def aux_index(self, name: str) -> int:
        """Index of an auxiliary output by name.

        Parameters
        ----------
        name : str
            A name of :attr:`aux_names`.
        """
        try:
            return self.aux_names.index(name)
        except ValueError:
            raise ParameterError("output", name, f"one of {list(self.aux_names)}") from None
