"""Joint position, velocity and acceleration limits: bounds on qdot itself, intersected into one box
(thesis §4.2, Table 6.2)."""

from __future__ import annotations

import numpy as np

from core.buffers import writer
from core.control.constraints.base import INF


class JointPositionLimits:
    """Joint position limits, part of W(qdot) (Quiroz-Omaña and Adorno 2018, §4.1.2; Table 6.2).

    k (q_max' - q) / T >= qdot >= k (q_min' - q) / T for the revolute joints, with the range shrunk by
    beta about its middle: q_max', q_min' = m +- beta (q_max - q_min) / 2, m = (q_max + q_min) / 2.
    (beta q_max, beta q_min taken literally would *widen* a positive lower limit such as the Jaco's
    0.82 rad.) Continuous joints are unlimited.
    """

    def __init__(self, lower: np.ndarray, upper: np.ndarray, gain: float, beta: float, period: float,
                 name: str = "W(q)"):
        self.name = name
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        finite = np.isfinite(lower) & np.isfinite(upper)
        lo, hi = np.where(finite, lower, 0.0), np.where(finite, upper, 0.0)
        mid = (lo + hi) / 2.0
        half = np.where(finite, beta * (hi - lo) / 2.0, INF)
        self.lower = np.where(finite, mid - half, -INF)
        self.upper = np.where(finite, mid + half, INF)
        self.rate = gain / period
        # k (q' - q) / T = k q' / T - (k / T) q; an unlimited joint gets rate 0 and keeps its bound of INF
        self._rates = np.where(finite, self.rate, 0.0)
        self._rate_lower = np.where(finite, self.rate * self.lower, -INF)
        self._rate_upper = np.where(finite, self.rate * self.upper, INF)
        self._tmp = np.zeros(len(lower))
        self._scaled = np.zeros(len(lower))

    def bounds(self, q, lower, upper):
        t, rq = self._tmp, self._scaled
        np.multiply(q, self._rates, out=rq)
        np.subtract(self._rate_lower, rq, out=t)
        np.maximum(lower, t, out=lower)
        np.subtract(self._rate_upper, rq, out=t)
        np.minimum(upper, t, out=upper)


class JointVelocityLimits:
    """Joint velocity limits, part of W(qdot): -qdot_max <= qdot <= qdot_max."""

    def __init__(self, limit: np.ndarray, name: str = "W(qdot)"):
        self.name = name
        self.limit = np.asarray(limit, dtype=float).copy()
        self._minus = -self.limit

    def bounds(self, q, lower, upper):
        np.maximum(lower, self._minus, out=lower)
        np.minimum(upper, self.limit, out=upper)


class JointBox:
    """W(qdot) as one box: :class:`JointPositionLimits` intersected with :class:`JointVelocityLimits`.

    The same bounds as starting from an unbounded box and tightening it with each limit in turn,
    max(k (q_min' - q) / T, -qdot_max) <= qdot <= min(k (q_max' - q) / T, qdot_max), optionally
    intersected with the acceleration bound |qdot - qdot_prev| <= dv (ours, see
    :class:`core.control.params.ControllerParams`), and already as the QP takes a box
    (:attr:`core.control.qp.ControlQP.box_ready`): upper >= lower (where the position limit asks for more
    than the velocity limit allows, the velocity limit wins: upper = lower), no bound beyond +-INF,
    and finite with finite velocity limits (:attr:`finite`). In plain floats: six joints, every control period (a numpy call costs about as much as the
    whole loop).
    """

    name = "W(q) & W(qdot)"

    def __init__(self, position: JointPositionLimits, velocity: JointVelocityLimits):
        self.position, self.velocity = position, velocity
        self._joints = list(zip(position._rates.tolist(), position._rate_lower.tolist(), position._rate_upper.tolist(),
                                np.maximum(velocity._minus, -INF).tolist(), np.minimum(velocity.limit, INF).tolist()))
        self.finite = bool(np.all(velocity.limit < INF))
        """Whether every box it writes is finite (the velocity limits are): what
        :attr:`core.control.qp.ControlQP.box_ready` asks for."""
        self._buffers = self._write_lower = self._write_upper = None

    def write(self, q, lower, upper, previous=None, dv: float | None = None):
        """Overwrite ``lower`` and ``upper`` with the box at ``q``; with ``previous`` and ``dv``, also
        lower = max(lower, min(previous - dv, upper)), then upper = min(upper, max(previous + dv, lower));
        last upper = max(upper, lower)."""
        lo, hi = [], []  # comparisons, not min()/max(): a builtin call costs more than the arithmetic
        bounded = dv is not None
        for qi, pi, (k, a, b, vmin, vmax) in zip(q.tolist(), (previous if bounded else q).tolist(), self._joints):
            kq = k * qi
            l, h = a - kq, b - kq
            if l < vmin:
                l = vmin
            if h > vmax:
                h = vmax
            if bounded:
                t = pi - dv  # l = max(l, min(previous - dv, h))
                if t > h:
                    t = h
                if t > l:
                    l = t
                t = pi + dv  # h = min(h, max(previous + dv, l))
                if t < l:
                    t = l
                if t < h:
                    h = t
            lo.append(l)
            hi.append(h if h > l else l)
        if self._buffers is None or lower is not self._buffers[0] or upper is not self._buffers[1]:
            self._buffers, self._write_lower, self._write_upper = (lower, upper), writer(lower), writer(upper)
        self._write_lower(*lo)  # struct on the arrays' memory: a third of numpy's cost from a list
        self._write_upper(*hi)
