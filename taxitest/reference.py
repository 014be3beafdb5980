"""The reference trajectory of the paper ("Reference Trajectory Generation"): waypoints joined by
straight legs and fillet arcs of radius q, travelled at constant speed v_ref (or, optionally, a
speed profile that slows for the arcs and stops at the end).

The geometry is exact (lines and circular arcs), so position, heading, velocity, curvature and
acceleration a_ref = s̈ T + κ ṡ² N come from closed forms at any time, not from a table.
Units: positions [m], angles [rad] (math angle, counter-clockwise from east), time [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taxitest.errors import InputError
from taxitest.frames import wrap_angle
from taxitest.interfaces import ReferenceSample

_ANGLE_EPS = 1e-9  # [rad] heading changes below this are straight through (no arc)
LENGTH_EPS = 1e-9  # [m] slack when checking that fillets fit their legs (the route planner checks with it too)
_TIE = 1e-12  # [m] project(): a later segment is taken only when nearer by more than this
_CELL = 8.0  # [m] side of project()'s grid cells
_HALF_DIAGONAL = 0.7072  # a cell's half-diagonal over its side (√2/2 rounded up)
_FAR = 1e-6  # [m] project() leaves out segments farther than this beyond the nearest; ≫ rounding and 4·n·_TIE
_MAX_CELLS = 1 << 16  # cells whose candidates a reference keeps


@dataclass(frozen=True)
class _Segments:
    """The path as consecutive segments; a line has curvature 0, an arc ±1/q."""

    s0: np.ndarray  # (m,) start length of each segment [m]
    length: np.ndarray  # (m,) [m]
    start: np.ndarray  # (m, 2) start point [m]
    theta0: np.ndarray  # (m,) unwrapped heading at the start [rad]
    kappa: np.ndarray  # (m,) signed curvature [1/m]
    center: np.ndarray  # (m, 2) arc centre (unused for lines) [m]


@dataclass(frozen=True)
class _Profile:
    """s(t) as pieces of constant acceleration: s = s0 + v0 τ + ½ α τ², τ = t − t0 ∈ [0, dt]."""

    t0: np.ndarray
    dt: np.ndarray
    s0: np.ndarray
    v0: np.ndarray
    alpha: np.ndarray



def _shifted(table: np.ndarray) -> np.ndarray:
    """table (rows, m) with its first column repeated in front: (rows, m + 1), column j + 1 being column j."""
    return np.concatenate([table[:, :1], table], axis=1)


def sample_times(duration: float, dt: float) -> np.ndarray:
    """t = 0, dt, 2dt, … and finally duration [s] (the last step may be shorter): where a reference of that
    duration is sampled every dt (Reference.samples)."""
    if not dt > 0:
        raise InputError(f"reference sampling step dt={dt!r}; expected a positive time in seconds")
    n = int(math.floor(duration / dt + 1e-9))
    t = np.arange(n + 1) * dt
    if duration - t[-1] > 1e-9 * max(dt, 1.0):
        t = np.append(t, duration)
    return t

class Reference:
    """A time-parametrised path made of lines and arcs (taxitest.interfaces.Reference). Build it with
    build_reference()."""

    def __init__(self, segments: _Segments, profile: _Profile, waypoints: np.ndarray, turn_radius: float):
        self._seg = segments
        self._prof = profile
        self.waypoints = waypoints
        self.turn_radius = turn_radius
        self.length = float(segments.s0[-1] + segments.length[-1])
        self.duration = float(profile.t0[-1] + profile.dt[-1])
        is_arc = segments.kappa != 0.0
        base = np.where(is_arc[:, None], segments.center, segments.start)
        b = np.divide(1.0, segments.kappa, out=np.zeros_like(segments.kappa), where=is_arc)
        c = np.where(is_arc, 0.0, 1.0)
        # one row per quantity, one column per segment (at_length's a, b, c): a segment's numbers in one gather;
        # column j + 1 is segment j, so searchsorted(..., "right") indexes it without the − 1 (column 0 is never
        # taken: s0[0] = 0 ≤ s, and NaN sorts last)
        self._seg_table = _shifted(np.array([segments.s0, segments.kappa, segments.theta0, base[:, 0], base[:, 1], b,
                                             c, np.cos(segments.theta0), np.sin(segments.theta0)]))
        # the profile's pieces likewise, with ½α (the value ½·α that s's formula multiplies τ² by)
        self._prof_table = _shifted(np.array([profile.t0, profile.dt, profile.s0, profile.v0, profile.alpha,
                                              0.5 * profile.alpha]))
        # a constant-speed reference (the paper's) is one piece: its numbers as plain floats, no gather
        self._one_piece = tuple(float(v) for v in self._prof_table[:, 1]) if len(profile.t0) == 1 else None
        # v0 [m/s] of one piece from t0 = s0 = 0 at constant speed (the paper's), for _s_of_t's short form
        self._constant_speed = None
        if self._one_piece is not None:
            t0, _, s0, v0, alpha, _ = self._one_piece
            if all(x == 0.0 and math.copysign(1.0, x) > 0.0 for x in (t0, s0, alpha)) and v0 > 0.0:
                self._constant_speed = v0
        ends, _, _ = self.at_length(segments.s0 + segments.length)
        r0 = segments.start - segments.center
        phi0 = np.arctan2(r0[:, 1], r0[:, 0])
        # per segment, as plain floats for project(): s0, length, start, θ0, κ, centre, start angle, end
        self._py_segments = [tuple(float(v) for v in row) for row in np.column_stack([
            segments.s0, segments.length, segments.start, segments.theta0, segments.kappa, segments.center,
            phi0, ends])]
        self._cells: dict[tuple[int, int], list] = {}  # project()'s candidates per grid cell, made when first asked

    @staticmethod
    def straight(start, end, speed: float) -> "Reference":
        """A single straight leg from start to end [m] at constant speed [m/s] (e.g. a runway roll)."""
        return build_reference(np.array([start, end], dtype=float), turn_radius=1.0, speed=speed)

    def __repr__(self) -> str:
        return (
            f"Reference(length={self.length:.1f} m, duration={self.duration:.1f} s, "
            f"{len(self.waypoints)} waypoints, q={self.turn_radius} m)"
        )

    def at_length(self, s):
        """Geometry at path length s [m] (clipped to [0, length]): (p (...,2), theta, kappa).

        One formula for lines and arcs, p = a + b (sin θ, −cos θ) + c σ (cos θ0, sin θ0), with per-segment
        a (start or centre), b (1/κ on arcs, 0 on lines), c (1 on lines, 0 on arcs) made once; this runs
        several times per control step on short arrays, where numpy's call overhead is the cost."""
        s = np.minimum(np.maximum(np.asarray(s, dtype=float), 0.0), self.length)
        p, theta, kappa, _, _ = self._geometry_at(s)
        return p, theta, kappa

    def _geometry_at(self, s):
        """(p, θ, κ, cos θ, sin θ) at path lengths s [m] already in [0, length] (or NaN)."""
        k = self._seg.s0.searchsorted(s, "right")  # the segment's column in _seg_table
        s0, kappa, theta0, ax, ay, b, c, cos0, sin0 = self._seg_table.take(k, axis=1)
        sigma = s - s0
        theta = theta0 + kappa * sigma
        c_sigma = c * sigma
        cos, sin = np.cos(theta), np.sin(theta)
        p = np.empty(np.shape(s) + (2,))
        p[..., 0] = ax + b * sin + c_sigma * cos0
        p[..., 1] = ay - b * cos + c_sigma * sin0
        return p, theta, kappa, cos, sin

    def _s_of_t(self, t):
        """(s [m], ṡ [m/s], s̈ [m/s²]) at times t [s]: s = s0 + v0 τ + ½ α τ² on the piece of tc = t clipped to
        [0, duration], τ = min(tc − t0, Δt); ṡ = max(v0 + α τ, 0); s clipped to [0, length]; ṡ = s̈ = 0 outside."""
        tc = np.minimum(np.maximum(t, 0.0), self.duration)
        outside = (t < 0.0) | (t > self.duration)
        if self._constant_speed is not None:
            # the same with t0 = s0 = α = +0 and v0 > 0 (the paper's reference), operation for operation:
            # τ = min(tc − 0, Δt) = tc; v0 + 0·τ; (0 + v0 τ) + (½·0) τ² = v0 τ + 0 since (½·0) τ² is +0 or NaN
            # (τ² ≥ +0); so ṡ and s need no clip at 0 (v0 > 0, s ≥ +0 or NaN), and s̈ is +0 everywhere
            v0 = self._constant_speed
            v = v0 + 0.0 * tc
            s = v0 * tc + 0.0
            alpha = np.zeros(t.shape)
        else:
            if self._one_piece is not None:
                t0, dt, s0, v0, alpha, half_alpha = self._one_piece
            else:  # the piece's column in _prof_table (t0[0] = 0 ≤ tc, NaN sorts last)
                k = self._prof.t0.searchsorted(tc, "right")
                t0, dt, s0, v0, alpha, half_alpha = self._prof_table.take(k, axis=1)
            tau = np.minimum(tc - t0, dt)
            v = np.maximum(v0 + alpha * tau, 0.0)
            s = np.maximum(s0 + v0 * tau + half_alpha * tau**2, 0.0)
            if t.ndim and self._one_piece is None:
                np.putmask(alpha, outside, 0.0)  # a row of the gathered copy
            else:
                alpha = np.where(outside, 0.0, alpha)
        if t.ndim:
            np.putmask(v, outside, 0.0)
        else:
            v = np.where(outside, 0.0, v)
        return np.minimum(s, self.length), v, alpha

    def sample(self, t) -> ReferenceSample:
        """The reference at time(s) t [s]. Before 0: the start point; after duration: the end point,
        both held still (zero velocity and acceleration)."""
        t = np.asarray(t, dtype=float)
        s, v, alpha = self._s_of_t(t)
        p, theta, kappa, c, sn = self._geometry_at(s)  # s is in [0, length] already
        lateral = kappa * v**2
        velocity = np.empty(t.shape + (2,))
        velocity[..., 0] = v * c
        velocity[..., 1] = v * sn
        acceleration = np.empty(t.shape + (2,))
        acceleration[..., 0] = alpha * c - lateral * sn
        acceleration[..., 1] = alpha * sn + lateral * c
        return ReferenceSample(t, p, theta, velocity, acceleration, kappa, s, v)

    def samples(self, dt: float) -> ReferenceSample:
        """The trajectory every dt [s]: t = 0, dt, 2dt, … and finally t = duration (the last step
        may be shorter)."""
        return self.sample(sample_times(self.duration, dt))

    def project(self, point) -> tuple[float, float]:
        """Nearest point of the path to a point [m]: (s along the path [m], signed cross-track
        distance [m], left of the direction of travel positive). Plain floats over the segments: this
        runs every control step, and a few dozen segments cost less this way than as numpy arrays.

        The segments are scanned in order, a later one taken when nearer by more than 1e-12 m; only the
        point's grid cell's candidates are scanned (_cell_segments), which gives the same answer."""
        qx, qy = float(point[0]), float(point[1])
        try:
            cell = (math.floor(qx / _CELL), math.floor(qy / _CELL))
        except (ValueError, OverflowError):  # NaN or inf: every segment, as the definition says
            return self._scan(self._py_segments, qx, qy)
        segments = self._cells.get(cell)
        if segments is None:
            segments = self._cell_segments(cell)
        return self._scan(segments, qx, qy)

    def _scan(self, segments, qx: float, qy: float) -> tuple[float, float]:
        best = (math.inf, 0.0, 0.0)
        for g in segments:
            found = self._py_foot(g, qx, qy)
            if found[0] < best[0] - _TIE:
                best = found
        return best[1], best[2]

    def _cell_segments(self, cell: tuple[int, int]) -> list:
        """The segments, in order, that can be the nearest to a point of a grid cell (side _CELL [m]).

        With the cell's centre c and half-diagonal r, a point q of the cell is within r of c, so
        d_j(q) ≥ d_j(c) − r for every segment j and the nearest distance m(q) ≤ min_j d_j(c) + r. A segment
        with d_j(c) > min_j d_j(c) + 2r + _FAR is therefore farther from q than m(q) + _FAR. Leaving such
        segments out of the scan changes nothing: among the at most n + 1 values of the kept distances
        within [m, m + _FAR/2] and m + _FAR/2 itself there is a gap wider than 4·_TIE, at some T; every scan
        takes the first distance below T (all before it are above T + 2·_TIE or none, so nearer by more than
        _TIE), and after that never one above T + 2·_TIE (every left-out one is), so every scan, full or
        kept, is the scan of the distances below T in order. Kept per cell (at most _MAX_CELLS cells)."""
        cx, cy = (cell[0] + 0.5) * _CELL, (cell[1] + 0.5) * _CELL
        r = _CELL * _HALF_DIAGONAL
        dist = [self._py_foot(g, cx, cy)[0] for g in self._py_segments]
        limit = min(dist) + 2.0 * r + _FAR
        segments = [g for g, d in zip(self._py_segments, dist) if d <= limit]
        if len(self._cells) < _MAX_CELLS:
            self._cells[cell] = segments
        return segments

    def project_at(self, t: float, point) -> tuple[float, float]:
        """project(point) for the path followed at time t [s] (one path here, so t does not matter;
        taxitest.pushback.PhasedReference picks the phase's path by t)."""
        return self.project(point)

    @staticmethod
    def _py_foot(g, qx: float, qy: float) -> tuple[float, float, float]:
        """(distance, s, signed cross-track) of the nearest point of one segment, in plain floats."""
        s0, length, sx, sy, th0, kappa, cx, cy, phi0, ex, ey = g
        if kappa == 0.0:
            c, sn = math.cos(th0), math.sin(th0)
            sigma = min(max((qx - sx) * c + (qy - sy) * sn, 0.0), length)
            theta = th0
            fx, fy = sx + sigma * c, sy + sigma * sn
        else:
            # angle swept from the arc's start radius to q's radius, in the direction of travel
            sign = 1.0 if kappa > 0.0 else -1.0
            dphi = sign * (math.atan2(qy - cy, qx - cx) - phi0)
            dphi = wrap_angle(dphi)
            if 0.0 <= dphi <= length * abs(kappa):
                sigma = dphi / abs(kappa)
            else:  # outside the arc's angular range: the nearer of its two ends
                sigma = 0.0 if math.hypot(qx - sx, qy - sy) <= math.hypot(qx - ex, qy - ey) else length
            theta = th0 + kappa * sigma
            fx, fy = cx + math.sin(theta) / kappa, cy - math.cos(theta) / kappa
        rx, ry = qx - fx, qy - fy
        dist = math.hypot(rx, ry)
        cross = math.cos(theta) * ry - math.sin(theta) * rx
        return dist, s0 + sigma, dist if cross >= 0.0 else -dist


def build_reference(
    waypoints,
    turn_radius: float,
    speed: float,
    *,
    max_lateral_accel: float | None = None,
    decel: float | None = None,
    accel: float | None = None,
    start_speed: float | None = None,
    stop_at_end: bool = False,
) -> Reference:
    """The reference through waypoints (n, 2) [m] with fillets of radius turn_radius q [m].

    Constant speed [m/s] by default (the paper). A speed profile is used when max_lateral_accel
    [m/s²], decel [m/s²], accel [m/s²], start_speed [m/s] or stop_at_end is given: it keeps
    v² κ ≤ max_lateral_accel on the arcs, changes speed at most at accel (default decel) and
    decel (default 1 m/s²), starts at start_speed (default speed) and ends at rest when stop_at_end.
    Fillets that do not fit their leg raise InputError naming the waypoint.
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2:
        raise InputError(f"reference waypoints have shape {wp.shape}; expected (n, 2) with n >= 2")
    if not (turn_radius > 0 and speed > 0):
        raise InputError(f"reference turn_radius={turn_radius!r} m, speed={speed!r} m/s; expected both positive")
    segments = _build_segments(wp, float(turn_radius))
    length = float(segments.s0[-1] + segments.length[-1])
    profiled = any(x is not None for x in (max_lateral_accel, decel, accel, start_speed)) or stop_at_end
    if not profiled:
        profile = _Profile(*(np.array([x]) for x in (0.0, length / speed, 0.0, float(speed), 0.0)))
    else:
        d = 1.0 if decel is None else float(decel)
        a = d if accel is None else float(accel)
        v_start = float(speed) if start_speed is None else float(start_speed)
        for key, value in (("decel", d), ("accel", a)):
            if not value > 0:
                raise InputError(f"reference {key}={value!r} m/s²; expected a positive acceleration")
        if max_lateral_accel is not None and not max_lateral_accel > 0:
            raise InputError(f"reference max_lateral_accel={max_lateral_accel!r} m/s²; expected positive")
        if not 0 <= v_start:
            raise InputError(f"reference start_speed={v_start!r} m/s; expected >= 0")
        caps = np.full(len(segments.s0), float(speed) ** 2)
        if max_lateral_accel is not None:
            arcs = segments.kappa != 0.0
            caps[arcs] = np.minimum(caps[arcs], max_lateral_accel / np.abs(segments.kappa[arcs]))
        bounds = np.append(segments.s0, length)
        profile = _speed_profile(bounds, caps, a, d, v_start**2, 0.0 if stop_at_end else caps[-1])
    return Reference(segments, profile, wp, float(turn_radius))


def _build_segments(wp: np.ndarray, q: float) -> _Segments:
    legs = np.diff(wp, axis=0)
    leg_len = np.hypot(legs[:, 0], legs[:, 1])
    bad = np.flatnonzero(leg_len < 1e-9)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"reference waypoints {i} and {i + 1} coincide; expected distinct consecutive waypoints")
    heading = np.arctan2(legs[:, 1], legs[:, 0])
    turn = wrap_angle(np.diff(heading))  # signed Δψ at waypoints 1..n-2
    if np.any(np.abs(turn) > math.pi - 1e-9):
        i = int(np.flatnonzero(np.abs(turn) > math.pi - 1e-9)[0]) + 1
        raise InputError(f"reference waypoint {i} is a U-turn (180°); no fillet can join its legs")
    theta = np.concatenate([[heading[0]], heading[0] + np.cumsum(turn)])  # unwrapped leg headings
    has_arc = np.abs(turn) > _ANGLE_EPS
    tangent_len = np.where(has_arc, q * np.tan(np.abs(turn) / 2), 0.0)
    # Leg i runs from waypoint i to i+1 and gives up the tangent lengths of fillets at both ends.
    need = np.zeros(len(leg_len))
    need[:-1] += tangent_len
    need[1:] += tangent_len
    short = np.flatnonzero(need > leg_len + LENGTH_EPS)
    if short.size:
        i = int(short[0])
        corners = [j for j in (i, i + 1) if 0 < j < len(wp) - 1 and has_arc[j - 1]]
        raise InputError(
            f"reference fillets of radius {q} m at waypoint {' and '.join(map(str, corners))} need "
            f"{need[i]:.2f} m of the {leg_len[i]:.2f} m leg from waypoint {i} to {i + 1}; "
            "expected a smaller turn radius or longer legs"
        )
    s0, lengths, starts, th0, kap, centers = [], [], [], [], [], []
    s = 0.0
    for i in range(len(leg_len)):
        u = legs[i] / leg_len[i]
        begin = wp[i] + u * (tangent_len[i - 1] if i > 0 else 0.0)
        line_len = leg_len[i] - need[i]
        line_len = max(line_len, 0.0)
        s0.append(s)
        lengths.append(line_len)
        starts.append(begin)
        th0.append(theta[i])
        kap.append(0.0)
        centers.append(np.zeros(2))
        s += line_len
        if i < len(turn) and has_arc[i]:
            sign = 1.0 if turn[i] > 0 else -1.0
            p1 = wp[i + 1] - u * tangent_len[i]
            left = np.array([-u[1], u[0]])
            s0.append(s)
            lengths.append(q * abs(turn[i]))
            starts.append(p1)
            th0.append(theta[i])
            kap.append(sign / q)
            centers.append(p1 + sign * q * left)
            s += q * abs(turn[i])
    keep = [j for j in range(len(lengths)) if lengths[j] > 0.0] or [0]
    columns = (np.array([xs[j] for j in keep], dtype=float) for xs in (s0, lengths, starts, th0, kap, centers))
    return _Segments(*columns)


def _speed_profile(bounds, caps, accel, decel, v2_start, v2_end) -> _Profile:
    """Fastest s(t) under piecewise-constant caps on v² (caps[i] on [bounds[i], bounds[i+1]]) with
    |acceleration| limits; v² is piecewise linear in s, so every piece has constant acceleration."""
    n = len(caps)
    # Forward pass (accelerate at most `accel`) and backward pass (decelerate at most `decel`),
    # each as per-interval linear pieces of v² in s, split where the ramp meets the cap.
    fwd = _ramp_pieces(bounds, caps, min(v2_start, caps[0]), 2 * accel, forward=True)
    bwd = _ramp_pieces(bounds, caps, min(v2_end, caps[-1]), 2 * decel, forward=False)
    knots = np.unique(np.concatenate([fwd[:, 0], fwd[:, 1], bwd[:, 0], bwd[:, 1]]))
    xs, ys = [], []
    for x0, x1 in zip(knots[:-1], knots[1:]):
        if x1 - x0 <= 0:
            continue
        f0, f1 = _eval_pieces(fwd, x0, x1)
        b0, b1 = _eval_pieces(bwd, x0, x1)
        xs.append(x0)
        ys.append(min(f0, b0))
        g0, g1 = f0 - b0, f1 - b1
        if g0 * g1 < 0:
            xc = x0 + (x1 - x0) * g0 / (g0 - g1)
            xs.append(xc)
            ys.append(f0 + (f1 - f0) * (xc - x0) / (x1 - x0))
    xs.append(knots[-1])
    ys.append(min(v2_end, caps[-1]) if n else 0.0)
    xs, v2 = np.array(xs), np.maximum(np.array(ys), 0.0)
    ds = np.diff(xs)
    keep = ds > 1e-12
    x0, ds, v2a, v2b = xs[:-1][keep], ds[keep], v2[:-1][keep], v2[1:][keep]
    va, vb = np.sqrt(v2a), np.sqrt(v2b)
    if np.any(va + vb <= 0.0):
        raise InputError(
            "reference speed profile stalls (zero speed inside the path); expected start_speed > 0 or accel > 0"
        )
    alpha = (v2b - v2a) / (2 * ds)
    dt = 2 * ds / (va + vb)  # exact for constant acceleration
    t0 = np.concatenate([[0.0], np.cumsum(dt)[:-1]])
    return _Profile(t0, dt, x0, va, alpha)


def _ramp_pieces(bounds, caps, v2_entry, slope, forward: bool) -> np.ndarray:
    """Rows (x0, x1, y0, y1) of v²(s): ramp at `slope` from the entry value, clipped by each cap."""
    n = len(caps)
    order = range(n) if forward else range(n - 1, -1, -1)
    rows = []
    y = v2_entry
    for i in order:
        a, b, c = bounds[i], bounds[i + 1], caps[i]
        y = min(y, c)
        span = b - a
        reach = (c - y) / slope  # distance to reach the cap
        if reach >= span:
            y_out = y + slope * span
            rows.append((a, b, y, y_out) if forward else (a, b, y_out, y))
        elif forward:
            rows += [(a, a + reach, y, c), (a + reach, b, c, c)]
            y_out = c
        else:
            rows += [(b - reach, b, c, y), (a, b - reach, c, c)]
            y_out = c
        y = y_out
    rows = np.array(rows, dtype=float)
    return rows[np.argsort(rows[:, 0], kind="stable")]


def _eval_pieces(rows: np.ndarray, x0: float, x1: float) -> tuple[float, float]:
    """Values at x0⁺ and x1⁻ of the piece that covers [x0, x1]."""
    mid = 0.5 * (x0 + x1)
    k = int(np.searchsorted(rows[:, 0], mid, side="right") - 1)
    a, b, ya, yb = rows[k]
    if b - a <= 0:
        return ya, yb
    slope = (yb - ya) / (b - a)
    return ya + slope * (x0 - a), ya + slope * (x1 - a)
