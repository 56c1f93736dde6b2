"""Traffic prediction of the warner: UKF estimation every 0.2 s and a 10 s PW look-ahead.

Grid. Positions are along the ego's lane relative to the stop bar (negative before it).
Cells are anchored to the road: cell g covers [20 g, 20 (g+1)) m, so the stop bar is a cell
boundary. The window is N = window_m / cell_m + 1 = 26 cells: the 25 cells from the one
holding the ego on (the 500 m ahead of it) and the cell behind it, because the paper's
interpolation of the ego's own speed uses the cell it has passed last (without it the ego's
measurement would fall half on the upstream ghost cell and bias the first cell). The window
slides by whole cells as the ego advances: state and covariance are shifted and the entering
cells start at the free-flow prior with its large variance. It slides back only when the ego
is more than half a cell behind its nominal cell (GNSS jitter at a cell boundary would
otherwise throw the last cell's estimate away at every sample).

Red cell. `sc` is the cell [-20 m, 0): the last cell before the stop bar, whose outflow is the
flow over the bar. While the signal is red its speed is 0 (paper eq. red-spd), its outflow
stops and the queue builds in it and upstream; with the paper's interpolation (each cell's
speed acts at its downstream edge, see `interpolation`) the vehicle speed is 0 exactly at the
bar. No red cell when there is no SignalTiming, when the phase is not RED (yellow, green and
UNKNOWN follow the model), or when the bar is outside the window (beyond it, or the ego past it).
The phase of each step k -> k+1 is `SignalTiming.phase_at(t_{k+1})`.

Vehicles. The ego and lead trajectories start from their measured state (moved to now at the
measured speed when the stamp is older) and follow x_{k+1} = x_k + dt v_k,
v_{k+1} = y(x_{k+1}) with y the interpolated cell speed of the predicted traffic state.

Lead sigma. Propagating all 105 sigma points (2n + 1 at n = 52) over 100 steps costs about
2.5 times the mean alone (measured 30 vs 12 us per PW step), which does not fit the 5 ms
cycle. The lead's position at the horizon depends on
the state mostly through g^T x, with g the sensitivity of sum_k dt y(x_lead + v_lead t_k) to
the cell speeds along its constant-speed path. A one-dimensional sigma set along the
covariance-weighted direction d = P g / sqrt(g^T P g) (points mean +- d, the 1-sigma points of
g^T x, weights 1/2) is propagated through the nonlinear model together with the mean in one
(3, N) batch, and the lead's sigma at each time is half the spread of the two trajectories.
It captures the uncertainty of the speeds the lead drives through (with their correlation
to the densities) at the cost of two extra rows, not of 104. It is the spread caused by the
filter's present uncertainty only (no process noise is added along the horizon), so it is
small, well under a metre, in free flow, where the speed relaxation (tau = 1 s) pulls every
point back to V_e = v0; it grows where the density is uncertain around the critical density
(queues, discharge).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rlrws.common.params import PAPER_TRAFFIC, TrafficParams
from rlrws.common.types import (
    FilterEstimate,
    Phase,
    SignalTiming,
    TrafficPrediction,
    VehicleState,
)
from rlrws.prediction.interpolation import measurement_matrix
from rlrws.prediction.pw_model import critical_density
from rlrws.prediction.rollout import rollout
from rlrws.prediction.settings import PredictorSettings
from rlrws.prediction.ukf import TrafficUKF


class TrafficPredictor:
    """Estimates the traffic ahead of the ego (`update`) and predicts 10 s of it (`predict`).

    Not thread-safe; one instance per ego. Time only comes in through the arguments.
    """

    def __init__(
        self, params: TrafficParams = PAPER_TRAFFIC, settings: PredictorSettings | None = None
    ) -> None:
        self.params = params
        self.settings = settings if settings is not None else PredictorSettings()
        s = self.settings
        n = round(params.window_m / params.cell_m) + 1
        if n < 3 or not math.isclose((n - 1) * params.cell_m, params.window_m):
            raise ValueError(
                f"window_m={params.window_m} is not a whole number (>= 2) of cell_m={params.cell_m}"
            )
        if s.free_flow_density_veh_per_m > critical_density(params):
            raise ValueError(
                f"free_flow_density_veh_per_m={s.free_flow_density_veh_per_m} exceeds the "
                f"critical density {critical_density(params):.4f} veh/m"
            )
        if params.v0_mps * params.dt_s >= params.cell_m:
            raise ValueError("v0 * dt must be below cell_m (CFL) for the upwind PW scheme")
        self.n_cells = n
        self.horizon_steps = round(params.horizon_s / params.dt_s)
        ones = np.ones(n)
        self._ukf = TrafficUKF(
            params,
            n,
            s.sigma_kappa,
            process_var=np.concatenate(
                (ones * s.process_std_density_veh_per_m**2, ones * s.process_std_speed_mps**2)
            ),
            prior_x=np.concatenate((ones * s.free_flow_density_veh_per_m, ones * params.v0_mps)),
            prior_var=np.concatenate(
                (ones * s.initial_std_density_veh_per_m**2, ones * s.initial_std_speed_mps**2)
            ),
        )
        self._first_cell: int | None = None
        self._t_s: float | None = None
        self._innovation_t_s: float | None = None  # when the filter's last update was

    # ---- state -------------------------------------------------------------------------

    @property
    def first_cell(self) -> int | None:
        """Road index g of the window's first cell (it covers [20 g, 20 g + 20) m)."""
        return self._first_cell

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Current estimate (density veh/m, speed m/s) of the window's cells (copies)."""
        n = self.n_cells
        return self._ukf.x[:n].copy(), self._ukf.x[n:].copy()

    @property
    def covariance(self) -> np.ndarray:
        """Current state covariance (copy)."""
        return self._ukf.P.copy()

    def estimate(self) -> FilterEstimate | None:
        """What the filter believes now (copies): its state and covariance over the window
        and the innovation of its last update; None before the first update."""
        first, t_s = self._first_cell, self._t_s
        if first is None or t_s is None:
            return None
        n = self.n_cells
        x = self._ukf.x
        innovation = self._ukf.innovation
        return FilterEstimate(
            t_s=t_s,
            first_edge_m=first * self.params.cell_m,
            cell_m=self.params.cell_m,
            density_veh_per_m=x[:n].copy(),
            speed_mps=x[n:].copy(),
            covariance=self._ukf.P.copy(),
            innovation_t_s=self._innovation_t_s if innovation is not None else None,
            innovation=innovation[0] if innovation is not None else None,
            innovation_covariance=innovation[1] if innovation is not None else None,
        )

    def cell_edges_m(self, first_cell: int) -> np.ndarray:
        return self.params.cell_m * (first_cell + np.arange(self.n_cells + 1, dtype=float))

    # ---- public API --------------------------------------------------------------------

    def update(
        self,
        now_s: float,
        ego: VehicleState,
        lead: VehicleState | None,
        connected: Sequence[VehicleState],
        signal: SignalTiming | None,
    ) -> None:
        """Predict the filter to now_s in model steps, slide the window, update with speeds.

        Measurements: the ego, the lead and every connected vehicle inside the window whose
        state is finite and not older than `max_measurement_age_s`. A non-finite now_s or
        ego leaves the filter untouched; nothing here raises on odd vehicle states. The first
        call, a gap over `max_gap_s` or time running backwards restarts from the prior.
        """
        if not (math.isfinite(now_s) and isinstance(ego, VehicleState) and ego.is_finite()):
            return
        dt = self.params.dt_s
        ego_x = self._x_now(ego, now_s)
        gap_s = math.inf if self._t_s is None else now_s - self._t_s
        if not -dt < gap_s <= self.settings.max_gap_s:  # first call, long gap, time ran back
            self._ukf.reset()
            self._first_cell = self._window_start(ego_x)
            self._t_s = now_s
        else:
            steps = round((now_s - self._t_s) / dt)
            for k in range(1, steps + 1):
                self._ukf.predict(self._red_cell(signal, self._t_s + k * dt, self._first_cell))
            self._t_s += max(steps, 0) * dt
            self._slide(ego_x)
        self._measure(now_s, ego, lead, connected)

    def predict(
        self,
        now_s: float,
        ego: VehicleState,
        lead: VehicleState | None,
        signal: SignalTiming | None,
    ) -> TrafficPrediction:
        """10 s look-ahead from the current estimate (the filter itself is not changed).

        Raises ValueError if now_s or the ego state is not finite (there is nothing to
        predict from); a non-finite lead is treated as no lead.
        """
        if not (math.isfinite(now_s) and isinstance(ego, VehicleState) and ego.is_finite()):
            raise ValueError(f"predict needs a finite now_s and ego state, got {now_s}, {ego}")
        p = self.params
        n, dt, horizon = self.n_cells, p.dt_s, self.horizon_steps
        ego_x = self._x_now(ego, now_s)
        first = self._first_cell
        if (
            first is None
            or self._t_s is None
            or not -0.5 * dt < now_s - self._t_s <= self.settings.max_gap_s
            or not 0.0 <= ego_x / p.cell_m - first < n
        ):
            # no estimate for this place and time: predict from the free-flow prior
            first = self._window_start(ego_x)
            x, cov, t_f = self._ukf.prior_x, np.diag(self._ukf.prior_var), now_s
        else:
            x, cov, t_f = self._ukf.x, self._ukf.P, self._t_s
        lag = max(round((now_s - t_f) / dt), 0)
        x_start = first * p.cell_m

        has_lead = isinstance(lead, VehicleState) and lead.is_finite()
        rows = [x]
        if has_lead:
            lead_x = self._x_now(lead, now_s)
            d = _lead_direction(cov, lead_x, max(lead.v_mps, 0.0), x_start, n, p, horizon)
            rows += [x + d, x - d]
        batch = np.asfortranarray(self._ukf.box(np.array(rows)))  # see TrafficUKF.transition
        rho, v = batch[:, :n], batch[:, n:]

        veh_rows = np.array([0, 0, 1, 2] if has_lead else [0], dtype=np.intp)
        veh_s = np.full(veh_rows.shape, (ego_x - x_start) / p.cell_m)  # in cells
        spd = np.full(veh_rows.shape, max(ego.v_mps, 0.0))
        if has_lead:
            veh_s[1:] = (lead_x - x_start) / p.cell_m
            spd[1:] = max(lead.v_mps, 0.0)

        red = self._red_cells(signal, [t_f + k * dt for k in range(1, lag + horizon + 1)], first)
        red_cells = np.array([-1 if c is None else c for c in red], dtype=np.int64)
        traj_rho, traj_v, traj_s, traj_spd = rollout(
            rho, v, red_cells, lag, veh_rows, veh_s, spd, p, dt
        )
        veh_x = x_start + p.cell_m * traj_s
        veh_x[0] = ego_x if not has_lead else (ego_x, lead_x, lead_x, lead_x)  # exact start

        return TrafficPrediction(
            t0_s=now_s,
            dt_s=dt,
            ego_x_m=veh_x[:, 0],
            ego_v_mps=traj_spd[:, 0],
            lead_x_m=veh_x[:, 1] if has_lead else None,
            lead_v_mps=traj_spd[:, 1] if has_lead else None,
            lead_x_std_m=0.5 * np.abs(veh_x[:, 2] - veh_x[:, 3]) if has_lead else None,
            cell_edges_m=self.cell_edges_m(first),
            density_veh_per_m=traj_rho[:, 0],
            speed_mps=traj_v[:, 0],
        )

    def step(
        self,
        now_s: float,
        ego: VehicleState,
        lead: VehicleState | None,
        connected: Sequence[VehicleState],
        signal: SignalTiming | None,
    ) -> TrafficPrediction:
        """`update` then `predict` at the same time: one cycle of the warner."""
        self.update(now_s, ego, lead, connected, signal)
        return self.predict(now_s, ego, lead, signal)

    # ---- internals ---------------------------------------------------------------------

    def _window_start(self, ego_x_m: float) -> int:
        """First cell of the window for an ego at ego_x_m: the cell behind the ego's."""
        return math.floor(ego_x_m / self.params.cell_m) - 1

    def _x_now(self, veh: VehicleState, now_s: float) -> float:
        """Position at now_s: moved on at the measured speed if the stamp is (not too) old."""
        age = now_s - veh.stamp_s
        if 0.0 < age <= self.settings.max_measurement_age_s:
            return veh.x_m + max(veh.v_mps, 0.0) * age
        return veh.x_m

    def _slide(self, ego_x: float) -> None:
        assert self._first_cell is not None
        g = self._window_start(ego_x)
        behind = ego_x < (self._first_cell + 0.5) * self.params.cell_m
        if g > self._first_cell or behind:
            self._ukf.shift(g - self._first_cell)
            self._first_cell = g

    def _red_cell(self, signal: SignalTiming | None, t_s: float, first_cell: int) -> int | None:
        """Window index of the cell before the stop bar while red at t_s, else None."""
        return self._red_cells(signal, (t_s,), first_cell)[0]

    def _red_cells(
        self, signal: SignalTiming | None, times_s: Sequence[float], first_cell: int
    ) -> list[int | None]:
        """`_red_cell` of each time (the signal's event ends read once for all)."""
        sc = -1 - first_cell
        if signal is None or not 0 <= sc < self.n_cells:
            return [None] * len(times_s)
        return [sc if phase is Phase.RED else None for phase in signal.phases_at(times_s)]

    def _measure(
        self,
        now_s: float,
        ego: VehicleState,
        lead: VehicleState | None,
        connected: Sequence[VehicleState],
    ) -> None:
        s = self.settings
        assert self._first_cell is not None
        sources = [(ego, s.ego_speed_std_mps)]
        if lead is not None:
            sources.append((lead, s.lead_speed_std_mps))  # type-checked with the others below
        sources += [(c, s.connected_speed_std_mps) for c in connected]
        pos, z, std = [], [], []
        for veh, sd in sources:
            if not isinstance(veh, VehicleState) or not veh.is_finite():
                continue
            if abs(now_s - veh.stamp_s) > s.max_measurement_age_s:
                continue
            cell = self._x_now(veh, now_s) / self.params.cell_m - self._first_cell
            if 0.0 <= cell < self.n_cells:
                pos.append(cell)
                z.append(min(max(veh.v_mps, 0.0), self.params.v0_mps))
                std.append(sd)
        self._ukf.update(np.array(pos), np.array(z), np.array(std))
        if pos:
            self._innovation_t_s = now_s


def _lead_direction(
    cov: np.ndarray,
    lead_x: float,
    lead_v: float,
    x_start: float,
    n: int,
    params: TrafficParams,
    horizon: int,
) -> np.ndarray:
    """1-sigma state perturbation d = P g / sqrt(g^T P g) for the lead (module docstring)."""
    t = params.dt_s * np.arange(1, horizon + 1)
    g = params.dt_s * measurement_matrix((lead_x + lead_v * t - x_start) / params.cell_m, n).sum(0)
    pg = cov @ g
    var = float(g @ pg)
    if not var > 0.0:
        return np.zeros_like(g)
    return pg / math.sqrt(var)
