"""The constrained QP of eq. (4.1)/(4.24) with a persistent, warm-started solver.

    min_qdot 1/2 qdot^T H qdot + g^T qdot   s.t.  box_lo <= qdot <= box_hi,  lower <= W qdot <= upper

One :class:`ControlQP` is built per action with a fixed number of rows; the sparsity pattern is
fixed (H upper triangle and [I; W] stored dense), so each step only updates values and re-solves
from the previous solution. OSQP is the default solver; DAQP (a dense active-set solver) can be
chosen behind the same interface. An infeasible or failed solve is reported in
:class:`QPResult.status`, never raised.

Rows that cannot be satisfied by construction — a (numerically) zero row of W whose bounds exclude
0, e.g. a distance gradient that vanishes while the bound asks for motion — are relaxed to contain 0
before the solver sees them; :attr:`ControlQP.relaxed_rows` counts them per solve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

SOLVERS = ("osqp", "daqp")
BIG = 1e30  # both solvers treat |bound| >= 1e30 as infinite
ZERO_ROW = 1e-12  # squared row norm below which a row is treated as zero
ACCEPT_VIOLATION = 1e-3  # an OSQP iterate at the iteration limit is used if no bound is violated by more
OSQP_SETTINGS = dict(
    verbose=False, eps_abs=1e-3, eps_rel=1e-3, polishing=True, warm_starting=True, max_iter=4000,
    adaptive_rho=False, check_termination=5, scaling=1,
)
"""Tolerances 1e-3 plus polishing: the polished solution is exact where the active set is clear
(within 1e-12 of DAQP's on recorded relaxed holds), and the ADMM iterate otherwise violates a row by
about 1 mm/s at most. Termination is checked every 5 iterations (OSQP's default 25 made a
warm-started solve run 25 iterations even when 5 were enough): on recorded relaxed holds this
halved the median iterations (125 -> 35) and the solve time against tolerances 1e-4, with the same
polished solutions. A fixed rho converged on every QP of
recorded closed-loop runs where adaptive rho sometimes hit the iteration limit (the relaxed hold's
cost is flat, lambda = 0.001, and its optimum often sits on a vertex of several constraints). The
iteration limit keeps a solve within the 5 ms period (~1-2 us per iteration). An iterate at the
limit that violates a bound by more than ACCEPT_VIOLATION is finished by DAQP if it is installed
(counted in ``ControlQP.fallbacks``), else reported as ``solver_error``. One Ruiz scaling pass
(OSQP's default is 10, redone on every matrix update): the rows are unit rows already, and on
recorded relaxed holds one pass took the same or fewer iterations (median 35 against 40) with the
same polished solutions, and halved the matrix update (6.5 -> 2.9 us)."""


SOLVED_NOTES = {1: "", 2: "solved inaccurately", 7: "iteration limit, feasible within tolerance"}
"""QPResult.message of an accepted OSQP solve, by OSQP status value."""


def _has_daqp() -> bool:
    try:
        import daqp  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(slots=True)
class QPResult:
    x: np.ndarray
    status: str  # "solved" | "infeasible" | "solver_error"
    message: str = ""
    iterations: int = 0


class ControlQP:
    """Persistent QP over n = 6 joint velocities with ``n_rows`` general rows.

    Fill :attr:`H`, :attr:`g`, :attr:`box_lo`, :attr:`box_hi`, :attr:`W`, :attr:`lower`,
    :attr:`upper` in place, then call :meth:`solve`.
    """

    def __init__(self, n_rows: int, n: int = 6, solver: str = "osqp"):
        if solver not in SOLVERS:
            raise ValueError(f"unknown QP solver {solver!r}; choose one of {', '.join(SOLVERS)}")
        self.n, self.m, self.solver = n, n_rows, solver
        self.H = np.zeros((n, n))
        self.g = np.zeros(n)
        self._Aall = np.zeros((n + n_rows, n))  # C order; rows [I; W]
        self._Aall[:n] = np.eye(n)
        self.W = self._Aall[n:]
        self._lu = np.zeros((2, n + n_rows))  # [l; u] of the QP, as DAQP and violation() take them
        self._l, self._u = self._lu[0], self._lu[1]
        self.lower, self.upper = self._l[n:], self._u[n:]
        # the bounds OSQP is handed (:meth:`_osqp_data`); with OSQP the box lives there (no copy per step)
        self._osqp_lu = np.zeros((2, n + n_rows))
        self._osqp_l, self._osqp_u = self._osqp_lu[0], self._osqp_lu[1]
        self._osqp_l_rows, self._osqp_u_rows = self._osqp_l[n:], self._osqp_u[n:]
        box = self._osqp_lu if solver == "osqp" else self._lu
        self.box_lo, self.box_hi = box[0, :n], box[1, :n]
        self._box_lu = box[:, :n]
        self.relaxed_rows = 0
        self._norms = np.zeros(n_rows)
        self._norms_col = self._norms[:, None]
        self._squares = np.zeros((n_rows, n))
        self._ones = np.ones(n)
        cols = np.concatenate([np.full(j + 1, j) for j in range(n)])
        rows = np.concatenate([np.arange(j + 1) for j in range(n)])
        self._triu = (rows, cols)  # CSC order of the upper triangle of H
        self._triu_flat = rows * n + cols  # the same, as indices into H.ravel()
        self._Px = np.zeros(len(rows))
        self._Ax = np.zeros(n * (n + n_rows))
        self._Ax_columns = self._Ax.reshape(n, n + n_rows)  # CSC values: the dense columns one after the other
        self._osqp = None
        self.fallbacks = 0  # OSQP solves finished by DAQP
        # numpy takes a Python float argument at a cost (~0.3 us a call): the constants as arrays
        self._big = np.full(n, BIG)
        self._minus_big = -self._big
        self._row_big = np.full(n_rows, BIG)
        self._row_minus_big = -self._row_big
        self._finite_lo = np.zeros(n_rows, dtype=bool)
        self._finite_hi = np.zeros(n_rows, dtype=bool)
        # OSQP's copy of the unit rows: the W part of its CSC values (the columns of [I; W] one after the other)
        self._Ax_columns[:, :n] = np.eye(n)
        self._unit_columns = self._Ax_columns[:, n:]  # the unit rows' transpose: OSQP's W columns, each contiguous
        self._H_flat = self.H.reshape(-1)
        # finding the redundant rows (:meth:`_osqp_data`): both extremes of every row over the box from one
        # product [lo; hi] [P; N]^T with P = max(W, 0), N = min(W, 0); 1-D and contiguous operands where it
        # can, since a numpy call on a strided or broadcast view costs up to twice as much
        self._zeros = np.zeros((n_rows, n))
        self._parts = np.zeros((2 * n_rows, n))  # [P; N]
        self._positive, self._negative = self._parts[:n_rows], self._parts[n_rows:]
        self._parts_t = self._parts.T
        self._part_reach = np.zeros((2, 2 * n_rows))  # [P lo, N lo; P hi, N hi]
        reach = self._part_reach
        self._part_views = (reach[0, :n_rows], reach[1, n_rows:], reach[1, :n_rows], reach[0, n_rows:])
        self._least, self._largest = np.zeros(n_rows), np.zeros(n_rows)  # the extremes of W_i qdot over the box
        self._redundant_sides = np.zeros((2, n_rows), dtype=bool)
        self._redundant_lo, self._redundant_hi = self._redundant_sides[0], self._redundant_sides[1]
        self._osqp_row_lu = self._osqp_lu[:, n:]
        # while no row has a lower bound (no equality), OSQP's lower row bounds stay -BIG (:meth:`_osqp_data`)
        self._osqp_l_rows.fill(-BIG)
        self._redundant_lo.fill(True)
        self._bounded_below = False
        self._row_signed_big = np.full((2, n_rows), BIG)
        self._row_signed_big[0] = -BIG
        self._unit = True  # whether W, lower and upper hold the unit rows (:meth:`_unit_rows`)
        self._pass = (self.W, self._norms, self._squares, self._ones, self.W.T, self._unit_columns, self._zeros,
                      self._positive, self._negative, self._box_lu, self._parts_t, self._part_reach, *self._part_views,
                      self._largest, self.upper, self._redundant_hi, self._osqp_u_rows, self._row_big)
        self.box_ready = False
        """Set by whoever fills the box when it already has box_lo <= box_hi, all finite
        (:class:`core.control.constraints.JointBox` does): :meth:`solve` then takes it as it is."""
        self.rows_bounded_below: bool | None = None
        """Whether some row may have a lower bound above -INF (an equality); False: none ever has
        (:attr:`core.control.constraints.Constraint.bounded_below`); None: look at every solve."""

    # ---- assembly ------------------------------------------------------------------------------
    def _box(self) -> None:
        """The box as the solvers take it: velocity limits win over a joint limit, and only the box can
        hold bounds beyond +-BIG (a limit of +-inf written by hand); rows use INF."""
        lo, hi = self.box_lo, self.box_hi
        np.maximum(hi, lo, out=hi)
        np.maximum(lo, self._minus_big, out=lo)
        np.minimum(hi, self._big, out=hi)

    def _row_norms(self) -> None:
        """The rows' norms into ``_norms``; a (numerically) zero row whose bounds exclude 0 is relaxed to
        contain it and counts as a unit row (:attr:`relaxed_rows`)."""
        norms = self._norms
        np.multiply(self.W, self.W, out=self._squares)
        self._squares.dot(self._ones, out=norms)  # squared row norms
        if norms.item(norms.argmin()) < ZERO_ROW:
            zero = norms < ZERO_ROW
            self.relaxed_rows = int(np.count_nonzero(zero & ((self.lower > 0) | (self.upper < 0))))
            self.lower[zero] = np.minimum(self.lower[zero], 0.0)
            self.upper[zero] = np.maximum(self.upper[zero], 0.0)
            norms[zero] = 1.0
        else:
            self.relaxed_rows = 0
        np.sqrt(norms, out=norms)

    def _unit_rows(self) -> None:
        """W, lower and upper divided by the row norms in place (an infinite bound stays infinite): unit
        rows, the same constraints, and the solver's tolerance means one velocity along every row's
        normal (a squared-distance or cone row would otherwise count in its own units). Done once per
        solve (DAQP's path, and OSQP's when it reads the QP's own rows back: :meth:`violation`)."""
        if self._unit or not self.m:
            return
        self._unit = True
        norms = self._norms
        np.divide(self.W, self._norms_col, out=self.W)
        lower, upper = self.lower, self.upper
        np.greater(lower, self._row_minus_big, out=self._finite_lo)
        np.divide(lower, norms, out=lower, where=self._finite_lo)
        np.less(upper, self._row_big, out=self._finite_hi)
        np.divide(upper, norms, out=upper, where=self._finite_hi)

    def _own_bounds(self) -> None:
        """The QP's own box and unit rows, as DAQP and :meth:`violation` read them (with OSQP the box lives
        in OSQP's bounds)."""
        if self.solver == "osqp":
            self._lu[:, : self.n] = self._box_lu
        self._unit_rows()

    def _sanitise(self) -> None:
        """Box and unit rows in place, as DAQP takes them (a handful of numpy calls on contiguous vectors,
        with no Python float arguments: this runs every control period)."""
        self._box()
        if self.m:
            self._row_norms()
            self._unit = False
            self._unit_rows()

    def solve(self) -> QPResult:
        """Solve the QP as filled in."""
        if self.solver == "osqp":
            return self._solve_osqp()
        self._sanitise()
        return self._solve_daqp()

    def resolve(self) -> QPResult:
        """Solve again with the rows of the last solve and the box as filled in now (a wider box after
        an infeasible solve). The rows are those the last solve used, its unit rows: W, lower and upper
        are divided by their norms in place first, then taken as filled in (DAQP's path leaves them so
        anyway)."""
        self._unit_rows()
        return self.solve()

    def _osqp_data(self) -> None:
        """What OSQP is handed, in one pass over the stacked rows: the unit rows (:meth:`_unit_rows`)
        straight into its matrix values, and the bounds of the QP divided by the row norms, except
        that a row the box alone keeps is unbounded. W, lower and upper stay as filled in.

        Row i is redundant given the box lo <= qdot <= hi when the largest W_i qdot over the box,
        W_i c + |W_i| r (c the box's centre, r its half-widths), is at most upper_i (likewise the
        smallest, W_i c - |W_i| r, and lower_i): the feasible set, hence the solution, is the same with
        or without it. OSQP gives an unbounded row the least rho (its ADMM penalty), so
        its iterations no longer bounce on rows that cannot bind. The acceleration bound makes the box
        small (max_acceleration T about the last command), so most rows are redundant at most steps:
        on the recorded relaxed holds of ``python -m core.bench constraints`` 4 of 15 rows remained
        (median, square target) and 2 of 12 (circle), and the median ADMM iterations fell from 40 to
        25 and from 55 to 25 (OSQP's solve from about 23 to 16 us and from 30 to 16 us), with the same
        polished solutions (within 1e-12 of DAQP's where the active set is clear, as before). The
        looser Cauchy-Schwarz bound W_i c + ||r|| (unit rows) dropped the same rows there and saves two
        numpy calls, but its different ADMM iterates (within tolerance) tipped the borderline tidy run
        "Fruit, then cup" (square regions) into knocking an object over in MuJoCo: kept exact. Rows
        handed to OSQP as ``BIG`` keep their bounds in ``violation`` and for DAQP, which see the QP's own.

        The test runs on the rows as filled in (the same test as on the unit rows: both sides divided
        by the row norm), on both sides of every row at once: the extremes W_i c -+ |W_i| r are
        sum_j min/max(W_ij lo_j, W_ij hi_j) = P lo + N hi and P hi + N lo with P = max(W, 0) and
        N = min(W, 0), from one product [lo; hi] [P; N]^T. An infinite
        bound (+-INF) is always redundant (a finite box, :attr:`box_ready`; the extremes are capped at
        +-BIG otherwise), so it reaches OSQP as +-BIG. About 15 numpy calls in all, each on contiguous
        arrays: a step's cost is their count.
        """
        if not self.box_ready:
            self._box()
        if not self.m:
            return
        # the arrays of this pass, looked up once (a few dozen attribute reads cost as much as two numpy calls)
        (W, norms, squares, ones, W_t, unit_columns, zeros, positive, negative, box_lu, parts_t, part_reach,
         p_lo, n_hi, p_hi, n_lo, largest, upper, redundant_hi, osqp_u_rows, row_big) = self._pass
        np.multiply(W, W, out=squares)  # the row norms, as _row_norms (inline: every control period)
        squares.dot(ones, out=norms)
        if norms.item(norms.argmin()) < ZERO_ROW:  # the least squared norm (argmin: a third of min()'s cost)
            self._row_norms()
        else:
            self.relaxed_rows = 0
            np.sqrt(norms, out=norms)
        self._unit = False
        np.divide(W_t, norms, out=unit_columns)  # unit rows, in CSC order (written along OSQP's columns)
        np.maximum(W, zeros, out=positive)
        np.minimum(W, zeros, out=negative)
        box_lu.dot(parts_t, out=part_reach)
        np.add(p_hi, n_lo, out=largest)
        if not self.box_ready:  # a box of +-BIG: an infinite bound stays redundant
            np.minimum(largest, row_big, out=largest)
        np.less_equal(largest, upper, out=redundant_hi)
        np.divide(upper, norms, out=osqp_u_rows)
        bounded = self.rows_bounded_below
        if bounded or (bounded is None and max(self.lower.tolist()) > -BIG):  # a row with a lower bound (an equality)
            self._bounded_below = True
            least = self._least
            np.add(p_lo, n_hi, out=least)
            if not self.box_ready:
                np.maximum(least, self._row_minus_big, out=least)
            np.greater_equal(least, self.lower, out=self._redundant_lo)
            np.divide(self.lower, norms, out=self._osqp_l_rows)
            np.copyto(self._osqp_row_lu, self._row_signed_big, where=self._redundant_sides)
            return
        if self._bounded_below:  # none now: -INF below every row, redundant, as OSQP gets it (-BIG)
            self._bounded_below = False
            self._osqp_l_rows.fill(-BIG)
            self._redundant_lo.fill(True)
        np.copyto(osqp_u_rows, row_big, where=redundant_hi)

    @property
    def redundant_rows(self) -> int:
        """Rows handed to OSQP unbounded at the last solve (:meth:`_osqp_data`)."""
        return int(np.count_nonzero(self._redundant_lo & self._redundant_hi))

    # ---- OSQP ----------------------------------------------------------------------------------
    def _setup_osqp(self) -> None:
        import osqp

        n, m = self.n, self.m
        rows, cols = self._triu
        indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
        P = sp.csc_matrix((self.H[rows, cols], rows, indptr), shape=(n, n))
        r = np.tile(np.arange(n + m), n)
        self._osqp_data()
        A = sp.csc_matrix((self._Ax.copy(), r, np.arange(0, n * (n + m) + 1, n + m)), shape=(n + m, n))
        self._osqp = osqp.OSQP()
        # polishing starts off and follows the active set from the first solve on (see _polish_next)
        self._osqp.setup(P, self.g.copy(), A, self._osqp_l.copy(), self._osqp_u.copy(), **{**OSQP_SETTINGS, "polishing": False})
        self._polishing = False
        # the compiled solver behind the wrapper: updating it directly skips the wrapper's copies
        self._core = getattr(self._osqp, "_solver", None)
        if not all(hasattr(self._core, a) for a in ("update_data_vec", "update_data_mat", "solve", "info", "solution")):
            self._core = None
        else:  # its bound methods, looked up once
            self._update_vec, self._update_mat, self._core_solve = (
                self._core.update_data_vec, self._core.update_data_mat, self._core.solve)
        # polishing on and off through the compiled solver's own settings (the wrapper's update_settings
        # walks every setting by name, ~3.5 us)
        self._settings = None
        if self._core is not None and hasattr(self._core, "get_settings") and hasattr(self._core, "update_settings"):
            settings = self._core.get_settings()
            if hasattr(settings, "polishing"):
                self._settings = settings

    def _solve_osqp(self) -> QPResult:
        if self._osqp is None:
            self._setup_osqp()
        else:
            Px, Ax = self._Px, self._Ax
            self._H_flat.take(self._triu_flat, out=Px)  # the method: np.take's dispatch costs more than the copy
            self._osqp_data()
            if self._core is not None:
                self._update_vec(self.g, self._osqp_l, self._osqp_u)  # q, l, u
                self._update_mat(Px, None, Ax, None)  # P_x, P_i, A_x, A_i: values only, same pattern
            else:
                self._osqp.update(Px=Px, q=self.g, Ax=Ax, l=self._osqp_l, u=self._osqp_u)
        info, sol = self._run_osqp()
        x = sol.x
        status = info.status_val
        if not (status == 1 and self._polishing and info.status_polish == 1):  # else polishing stays on (_polish_next)
            self._polish_next(info, sol)
        if status == 1 or status == 2 or (status == 7 and self.violation(x) <= ACCEPT_VIOLATION):
            return QPResult(x, "solved", SOLVED_NOTES[status], info.iter)  # x: the wrapper's own copy
        if status in (3, 4):
            return QPResult(np.zeros(self.n), "infeasible", f"OSQP: {info.status}", int(info.iter))
        if status == 7 and _has_daqp():  # rare ADMM stall on a degenerate vertex: finish with the active-set solver
            self.fallbacks += 1
            self._own_bounds()
            res = self._solve_daqp()
            if res.status == "solved":
                self._osqp.warm_start(x=res.x)
                res.message = f"OSQP stopped at its iteration limit ({info.iter}); solved with DAQP"
            return res
        return QPResult(np.zeros(self.n), "solver_error", f"OSQP: {info.status}", int(info.iter))

    def _run_osqp(self):
        if self._core is not None:
            self._core_solve()
            return self._core.info, self._core.solution  # each access builds a new wrapper: read once
        res = self._osqp.solve(raise_error=False)
        return res.info, res  # with .x and .y

    def _polish_next(self, info, sol) -> None:
        """Polish the next solve only if this one had an active constraint (a nonzero dual).

        A solve polished with success had one (its polished dual is that of the active set): the caller
        then leaves polishing on without this call, and without reading the dual back (``status_polish``
        is 1 only then; OSQP leaves it as it was on a solve it did not polish).

        OSQP 1.x prints "Polishing not needed - no active set detected" on every solve whose optimum
        has no active constraint, whatever ``verbose`` says (osqp/osqp#785); polishing such a
        solve does nothing anyway. The few lines left (OSQP guesses the active set on its scaled
        data) are dropped by :mod:`core.control.solver_output` in the CLIs and the studio. Consecutive control steps share their active set almost always.
        """
        y = sol.y
        active = y is not None and float(y.dot(y)) > 1e-18  # a nonzero dual: ||y|| > 1e-9
        if active != self._polishing:
            self._polishing = active
            if self._settings is not None:
                self._settings.polishing = active
                self._core.update_settings(self._settings)
            else:
                self._osqp.update_settings(polishing=active)

    def violation(self, x: np.ndarray) -> float:
        """Largest bound violation of ``x`` (0 when feasible), over the unit rows of the last solve."""
        self._own_bounds()
        ax = self._Aall @ x
        return float(max(0.0, np.max(ax - self._u), np.max(self._l - ax)))

    # ---- DAQP ----------------------------------------------------------------------------------
    def _solve_daqp(self) -> QPResult:
        import daqp

        sense = np.where(self._l == self._u, 5, 0).astype(np.int32)
        x, _, flag, info = daqp.solve(self.H, self.g, self.W, self._u, self._l, sense)
        if flag >= 1:
            return QPResult(np.asarray(x), "solved", "", int(info.get("iterations", 0)))
        kind = "infeasible" if flag == -1 else "solver_error"
        return QPResult(np.zeros(self.n), kind, f"DAQP exit flag {flag}", int(info.get("iterations", 0)))
