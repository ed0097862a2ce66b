"""The simulator: integrate the plant under its inputs along the guideway, then derive outputs.

Adaptive Runge–Kutta (``solve_ivp``, DOP853 by default) with the scenario's stated
``rtol``/``atol``. The integration stops at every joint of the guideway and restarts on
the next stretch, whose frame series extend smoothly past their ends, so no step straddles
a jump in curvature. Dense output is sampled at ``output_rate_hz``.
"""

from __future__ import annotations

import importlib
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.control import sampling
from atn_viz.control.feedback import FeedbackLinearization, Inputs, OpenLoopInputs
from atn_viz.control.settings import Actuators, Sensors
from atn_viz.dynamics.forces import total_wind_N, wind_series
from atn_viz.dynamics.plant import Plant
from atn_viz.dynamics.suspended import state_parts, state_rate
from atn_viz.errors import InputError
from atn_viz.geometry.frames import Frames, Rows, Vec
from atn_viz.geometry.stations import wrap_station, wrap_stations
from atn_viz.geometry.track import Track
from atn_viz.scenario import Scenario
from atn_viz.sim.codes import (
    DIVERGED,
    EVENT,
    FAILED,
    FINISHED,
    MAX_SPEED_MPS,
    MAX_TILT_RATE_RADPS,
    UPPER,
)
from atn_viz.sim.metrics import compute_metrics
from atn_viz.sim.result import SimulationResult
from atn_viz.sim.samples import cabin_outputs, suspended_cabin_outputs

Array = NDArray[np.float64]


@dataclass
class _Segment:
    t0: float
    t1: float
    sol: Any  # states (4 or 10, m) at times (m,) in [t0, t1]: an OdeSolution or DenseSteps


@dataclass
class _Leg:
    """One call of the integrator: how it stopped, where, and its dense output."""

    status: int  # FINISHED, EVENT or FAILED
    event: int  # DIVERGED, UPPER or LOWER when status is EVENT
    t_end: float
    y_end: Array
    sol: Any
    message: str


class _Pieces:
    """Dense outputs of consecutive integrations (a sampled run's, one per held input) as
    one: states at times ``t`` (each in the piece holding it)."""

    def __init__(self, pieces: list[tuple[float, float, Any]]):
        self.starts = np.array([p[0] for p in pieces])
        self.sols = [p[2] for p in pieces]

    def __call__(self, t: Array) -> Array:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        which = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.sols) - 1)
        out: Array | None = None
        for i in np.unique(which):
            sel = which == i
            part = np.asarray(self.sols[i](t[sel]))
            if out is None:
                out = np.empty((part.shape[0], t.size))
            out[:, sel] = part
        assert out is not None
        return out


@dataclass
class _Sampler:
    """The sampled controller of one run (docs/model.md, "Sampled-data control"): its
    breakpoints, the noise drawn for every sample, the estimator's gains, the actuators'
    limits per sample, and its state (``S``, the estimate ``x``) with what it kept: each
    sample's inputs and expected accelerations (``cmds``), readings and estimates."""

    t_samples: Array  # (n,)
    B: Array  # (m, 3)
    noise: Array  # (n, 4)
    K: Array  # (4, 2)
    lim: Array  # (4,)
    S: Array
    x: Array  # (4,)
    cmds: Array  # (n, 4)
    seen: Array  # (n, 4)
    est: Array  # (n, 4)

    def applied_at(self, t: Array) -> tuple[Array, Array]:
        """The inputs applied at times ``t`` (the applications made so far)."""
        return sampling.applied_at(self.B[: int(self.S[sampling.NEXT])], self.cmds, t)

    @classmethod
    def of(cls, scenario: Scenario) -> _Sampler:
        c = scenario.controller
        assert c is not None and c.rate_hz is not None
        rate, T = c.rate_hz, scenario.duration_s
        n = math.floor(T * rate + 1e-9) + 1
        sensors = scenario.sensors or Sensors()
        rng = np.random.default_rng(sensors.seed)
        noise = rng.standard_normal((n, 4)) * np.array(sensors.noise)
        disturbance = (sensors.disturbance_accel_mps2, sensors.disturbance_tilt_accel_radps2)
        K = sampling.kalman_gains(rate, sensors.noise, disturbance, sensors.estimator == "kalman")
        lim = np.array((scenario.actuators or Actuators()).limits(rate))
        return cls(
            t_samples=np.arange(n) / rate,
            B=sampling.breakpoints(rate, c.delay_s, T),
            noise=noise,
            K=K,
            lim=lim,
            S=sampling.new_state(),
            x=np.zeros(4),
            cmds=np.zeros((n, 4)),
            seen=np.full((n, 4), np.nan),
            est=np.full((n, 4), np.nan),
        )


ENGINES = ("auto", "compiled", "reference")
#: a streamed run is sent in this many chunks of simulated time, none shorter than the minimum
STREAM_CHUNKS = 50
STREAM_MIN_CHUNK_S = 5.0


def warm_up_compiled() -> float | None:
    """Compile the compiled engine now (or load it from disk); the seconds it took, or
    ``None`` when numba is missing or refuses (runs then use the reference). Never raises.

    Well under a second with the disk cache, about 15 s the first time on a machine
    (``benchmarks/run.py compiled_start``). The editor calls this in a background thread
    at start and a sweep before it starts its workers, so no interactive run waits for it.
    """
    from dataclasses import replace

    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.resources import default_scenario

    t0 = time.perf_counter()
    try:
        scn, cg = load_scenario(default_scenario())
        Simulation(replace(scn, duration_s=0.05), cg, engine="compiled").run()
    except Exception:  # no numba, or no compiler: the runs fall back themselves
        return None
    return time.perf_counter() - t0


def compiled_unsupported(scenario: Scenario) -> str | None:
    """Why the compiled engine cannot run ``scenario``, or ``None`` when it can."""
    if scenario.vehicle.model == "sympy":
        return 'it runs the general and planar models, and the plant is "sympy"'
    if scenario.solver.method != "DOP853":
        return f'it integrates with DOP853, and the scenario asks for "{scenario.solver.method}"'
    return None


class Simulation:
    """A prepared run: tracks, plant, inputs. :meth:`run` integrates it.

    Parameters
    ----------
    scenario : Scenario
    controller_guideway : Guideway, optional
        The frame the controller's general model sees (thesis study 6); default the plant's.
    engine : {"auto", "compiled", "reference"}
        ``auto`` runs the compiled engine where it applies (:func:`compiled_unsupported`)
        and numba imports, else the reference Python path; ``compiled`` insists on it.
    """

    def __init__(self, scenario: Scenario, controller_guideway: Any = None, engine: str = "auto"):
        try:
            self._prepare(scenario, controller_guideway)
            self.engine = self._choose_engine(engine)
            self._auto = engine == "auto"
        except InputError as exc:
            raise exc.located(scenario.source or scenario.name) from None
        self._model: Any = None  # the compiled engine's Model, built on first use

    def _choose_engine(self, engine: str) -> str:
        """``"compiled"`` where it applies (and numba imports), else ``"reference"``."""
        if engine not in ENGINES:
            raise InputError(f"expected one of {ENGINES}, got {engine!r}", key="engine")
        if engine == "reference":
            return engine
        scn = self.scenario
        why = compiled_unsupported(scn)
        if why is None:
            try:
                # numba imported where atn_viz.jit configures it (its cache, no yaml) first
                importlib.import_module("atn_viz.jit")
                import numba  # noqa: F401
            except ImportError:
                why = "numba is not installed"
        if why is None:
            return "compiled"
        if engine == "compiled":
            raise InputError(f"the compiled engine cannot run this scenario: {why}", key="engine")
        return "reference"

    def _prepare(self, scenario: Scenario, controller_guideway: Any) -> None:
        self.scenario = scenario
        g = scenario.guideway
        self.track = Track.of(g)
        self.plant = Plant(scenario.vehicle, g)
        self.inputs: Inputs
        self.model_track: Track | None = None
        if scenario.controller is not None:
            c = scenario.controller
            assert scenario.profile is not None
            model_vehicle = (c.vehicle or scenario.vehicle).replace(model=c.model)
            cg = controller_guideway or g
            model = Plant(model_vehicle, cg, with_disturbances=False)
            if cg is not g:
                self.model_track = Track.of(cg)
            lookup = _Lookup(self.model_track or self.track)
            self.inputs = FeedbackLinearization(
                c, scenario.profile, model, scenario.initial.s_m, lookup
            )
        else:
            assert scenario.open_loop is not None
            self.inputs = OpenLoopInputs(scenario.open_loop, scenario.vehicle.gravity_mps2)
        self.evaluations = 0
        self.sampler: _Sampler | None = None  # a sampled controller's, made by each run

    # -- the right-hand side ------------------------------------------------------------
    def _rhs(
        self, stretch: int | None, lap_offset: float, held: tuple[float, float] | None = None
    ) -> Callable[[float, Array], list[float]]:
        """The plant's right-hand side under the controller (``held``: a sampled
        controller's inputs, held over the integration)."""
        track, plant, inputs, winds = self.track, self.plant, self.inputs, self.scenario.winds
        model_track = self.model_track
        L, closed = track.length_m, track.closed

        def rhs(t: float, y: Array) -> list[float]:
            self.evaluations += 1
            s, q, s_dot, q_dot = float(y[0]), float(y[1]), float(y[2]), float(y[3])
            local = s - lap_offset
            if stretch is None:
                local = wrap_station(local, L, closed)
            st = track.station(local, stretch)
            mf = None
            if model_track is not None:
                mt = model_track
                m = mt.station(wrap_station(local, mt.length_m, mt.closed))
                mf = (m.rows, m.k, m.dk)
            if held is None:
                F_P, T_A, _, _ = inputs(t, s, s_dot, q, q_dot, st.rows, st.k, st.dk, mf)
            else:
                F_P, T_A = held
            wind = total_wind_N(winds, t) if winds else (0.0, 0.0, 0.0)
            if plant.suspension is not None:  # the controller measures s and the actuator's q
                x = [float(v) for v in y]
                acc = plant.suspended_accelerations(st.rows, st.k, st.dk, x, F_P, T_A, wind)
                return [float(v) for v in state_rate(x, acc)]
            s_dd, q_dd = plant.accelerations(
                s, st.rows, st.k, st.dk, s_dot, q, q_dot, F_P, T_A, wind
            )
            return [s_dot, q_dot, float(s_dd), float(q_dd)]

        return rhs

    # -- integration --------------------------------------------------------------------
    def run(
        self,
        progress: Callable[[float], None] | None = None,
        on_samples: Callable[[SimulationResult], None] | None = None,
    ) -> SimulationResult:
        """Integrate the whole run and derive its outputs.

        ``on_samples`` receives the samples as they are computed, a chunk of simulated time
        at a time (:data:`STREAM_CHUNKS` chunks a run), for a live viewer; the integrator
        then also stops at each chunk's end, which moves its steps within the tolerance.
        """
        scn = self.scenario
        wall0 = time.perf_counter()
        T = scn.duration_s
        track = self.track
        last_stretch = len(track.stretch_pieces) - 1
        margin = track.hysteresis_m
        ini = scn.initial
        y = np.array(self.plant.initial_state(ini.s_m, ini.s_dot_mps, ini.q_rad, ini.q_dot_radps))
        t = t_final = 0.0
        segments: list[_Segment] = []
        end_reason = "duration"
        stops = 0
        stalls = 0
        chunk = max(STREAM_MIN_CHUNK_S, T / STREAM_CHUNKS)
        self.sampler = _Sampler.of(scn) if scn.sampled else None
        leg_of = self._leg if self.sampler is None else self._sampled_leg
        sent = 0.0  # samples before this time went to on_samples
        while t < T:
            # a stretch is left only ``margin`` past its ends, so a state on a joint (at
            # rest, dwelling, or just stepped across) starts inside the stretch it is in
            at = track.locate(float(y[0]), forward=y[2] >= 0.0)
            lo, hi = at.lo_m - margin, at.hi_m + margin
            t_stop = T if on_samples is None else min(T, t + chunk)
            leg = leg_of(t, t_stop, y, at.stretch, at.offset_m, lo, hi)
            t_end = leg.t_end
            t_final = t_end
            if t_end > t:
                segments.append(_Segment(t, t_end, leg.sol))
                stalls = 0
            else:
                stalls += 1
            y_end = leg.y_end.copy()
            if progress is not None:
                progress(min(t_end / T, 1.0))
            if on_samples is not None and t_end - sent >= chunk and t_end < T:
                on_samples(self._outputs(segments, t_end, "running", window=(sent, t_end)))
                sent = t_end
            if leg.status == FAILED or not np.all(np.isfinite(y_end)):
                end_reason = f"failed: integration stopped at t = {t_end:.6g} s ({leg.message})"
                break
            if leg.status == FINISHED:
                t, y = t_end, y_end
                if t < T:  # a chunk's end: go on from there
                    continue
                break
            if leg.event == DIVERGED:
                end_reason = (
                    f"failed: diverged at t = {t_end:.6g} s "
                    f"(ṡ = {y_end[2]:.3g} m/s, q̇ = {y_end[3]:.3g} rad/s)"
                )
                break
            hit_hi = leg.event == UPPER
            t = t_end
            y = y_end
            stops += 1
            if not track.closed and hit_hi and at.stretch == last_stretch:
                end_reason = "end_of_guideway"
                break
            if not track.closed and not hit_hi and at.stretch == 0:
                end_reason = f"failed: left the guideway at its start (t = {t:.6g} s)"
                break
            if stalls > 3:
                end_reason = f"failed: no progress at a joint (t = {t:.6g} s, s = {y[0]:.6g} m)"
                break
        result = self._outputs(segments, t_final if end_reason != "duration" else T, end_reason)
        if on_samples is not None:
            on_samples(result.subset(result.t_s >= sent) if sent > 0.0 else result)
        result.joint_stops = stops
        result.rhs_evaluations = self.evaluations
        result.engine = self.engine
        result.metrics["wall_s"] = time.perf_counter() - wall0
        return result

    def _fall_back(self, exc: Exception) -> None:
        """After the compiled engine raised ``exc``: re-raise it unless the engine was chosen
        automatically and numba failed, else warn and run the reference path from now on."""
        from numba.core.errors import NumbaError

        if not (self._auto and isinstance(exc, NumbaError)):
            raise exc
        warnings.warn(
            f"the compiled engine failed ({type(exc).__name__}); running the reference Python path",
            RuntimeWarning,
            stacklevel=3,
        )
        self.engine = "reference"

    def _compiled_leg(
        self, t: float, T: float, y: Array, stretch: int | None, offset: float, lo: float, hi: float
    ) -> _Leg:
        from atn_viz.sim import compiled

        solver = self.scenario.solver
        if self._model is None:
            self._model = compiled.model_of(self)
        status, event, t_end, y_end, ts, y_old, F, nfev = compiled.integrate(
            self._model,
            t,
            T,
            y,
            solver.rtol,
            solver.atol,
            offset,
            -1 if stretch is None else stretch,
            lo,
            hi,
            (MAX_SPEED_MPS, MAX_TILT_RATE_RADPS),
        )
        self.evaluations += nfev
        message = "Required step size is less than spacing between numbers."
        return _Leg(status, event, t_end, y_end, compiled.DenseSteps(ts, y_old, F), message)

    def _leg(
        self,
        t: float,
        T: float,
        y: Array,
        stretch: int | None,
        offset: float,
        lo: float,
        hi: float,
        held: tuple[float, float] | None = None,
    ) -> _Leg:
        """Integrate from ``t`` towards ``T`` on one stretch (or anywhere, ``stretch=None``);
        ``held``: a sampled controller's inputs (the reference path; the compiled engine
        holds them in :meth:`_sampled_leg`)."""
        solver = self.scenario.solver
        if self.engine == "compiled" and held is None:
            try:
                return self._compiled_leg(t, T, y, stretch, offset, lo, hi)
            except Exception as exc:
                self._fall_back(exc)
        events: list[Callable[[float, Array], float]] = [_diverged]
        if stretch is not None:
            events += [_crossing(hi, +1), _crossing(lo, -1)]
        from scipy.integrate import solve_ivp  # the reference path only: ~0.3 s to import

        sol = solve_ivp(
            self._rhs(stretch, offset, held),
            (t, T),
            y,
            method=solver.method,
            rtol=solver.rtol,
            atol=solver.atol,
            events=events,
            dense_output=True,
        )
        event = -1
        if sol.status == 1:
            event = next(i for i, te in enumerate(sol.t_events) if te.size)
        status = {0: FINISHED, 1: EVENT}.get(sol.status, FAILED)
        return _Leg(status, event, float(sol.t[-1]), sol.y[:, -1], sol.sol, sol.message)

    def _sampled_leg(
        self, t: float, T: float, y: Array, stretch: int | None, offset: float, lo: float, hi: float
    ) -> _Leg:
        """:meth:`_leg` under the sampled controller: breakpoint to breakpoint with the
        inputs held, the samples taken and inputs applied at each (the compiled engine:
        all of it in :func:`~atn_viz.sim.compiled.sampled_leg`)."""
        sp = self.sampler
        assert sp is not None
        if self.engine == "compiled":
            try:
                return self._compiled_sampled_leg(t, T, y, stretch, offset, lo, hi)
            except Exception as exc:
                self._fall_back(exc)
        S, B, x = sp.S, sp.B, sp.x
        pieces: list[tuple[float, float, Any]] = []
        while True:
            i = int(S[sampling.NEXT])
            while i < B.shape[0] and B[i, 0] <= t:
                k = int(B[i, 2])
                if B[i, 1] == sampling.SAMPLE:
                    sampling.sample_begin(S, x, sp.seen[k], y, B[i, 0], k, sp.noise, sp.K)
                    sp.est[k] = x
                    F, T_A, mf = self._command(float(B[i, 0]), x)
                    sampling.sample_end(S, sp.cmds, k, mf, F, T_A, sp.lim)
                else:
                    sampling.sample_apply(S, x, sp.cmds, k, B[i, 0])
                i += 1
            S[sampling.NEXT] = i
            t_next = min(float(B[i, 0]), T) if i < B.shape[0] else T
            held = (float(S[sampling.F_APPLIED]), float(S[sampling.T_APPLIED]))
            leg = self._leg(t, t_next, y, stretch, offset, lo, hi, held)
            pieces.append((t, leg.t_end, leg.sol))
            if leg.status != FINISHED or leg.t_end >= T:
                return _Leg(
                    leg.status, leg.event, leg.t_end, leg.y_end, _Pieces(pieces), leg.message
                )
            t, y = leg.t_end, leg.y_end

    def _command(self, t: float, x: Array) -> tuple[float, float, Any]:
        """The feedback law at the estimate ``x = [s, ṡ, q, q̇]``, on the frames there."""
        assert isinstance(self.inputs, FeedbackLinearization)
        s, s_dot, q, q_dot = (float(v) for v in x)
        tr = self.track
        st = tr.station(wrap_station(s, tr.length_m, tr.closed))
        mf = None
        if self.model_track is not None:
            mt = self.model_track
            m = mt.station(wrap_station(s, mt.length_m, mt.closed))
            mf = (m.rows, m.k, m.dk)
        F_P, T_A, _, _, model = self.inputs.command(t, s, s_dot, q, q_dot, st.rows, st.k, st.dk, mf)
        return float(F_P), float(T_A), model

    def _compiled_sampled_leg(
        self, t: float, T: float, y: Array, stretch: int | None, offset: float, lo: float, hi: float
    ) -> _Leg:
        from atn_viz.sim import compiled

        sp, solver = self.sampler, self.scenario.solver
        assert sp is not None
        if self._model is None:
            self._model = compiled.model_of(self)
        status, event, t_end, y_end, ts, y_old, F, nfev = compiled.sampled_leg(
            self._model,
            t,
            T,
            y,
            solver.rtol,
            solver.atol,
            offset,
            -1 if stretch is None else stretch,
            lo,
            hi,
            (MAX_SPEED_MPS, MAX_TILT_RATE_RADPS),
            sp.B,
            sp.noise,
            sp.K,
            sp.lim,
            sp.S,
            sp.x,
            sp.cmds,
            sp.seen,
            sp.est,
        )
        self.evaluations += nfev
        message = "Required step size is less than spacing between numbers."
        return _Leg(status, event, t_end, y_end, compiled.DenseSteps(ts, y_old, F), message)

    # -- outputs ----------------------------------------------------------------------
    def _outputs(
        self,
        segments: list[_Segment],
        t_last: float,
        end_reason: str,
        window: tuple[float, float] | None = None,
    ) -> SimulationResult:
        scn = self.scenario
        rate = scn.output_rate_hz
        n = math.floor(min(t_last, scn.duration_s) * rate + 1e-9) + 1 if segments else 0
        times = np.arange(n) / rate
        if window is not None:  # a streamed chunk: the samples in [from, to)
            times = times[(times >= window[0]) & (times < window[1])]
        elif segments and times.size and times[-1] < t_last - 1e-9:
            times = np.append(times, t_last)  # the final state of a run that ended early
        states = np.zeros((self.plant.state_size, times.size))
        for i, seg in enumerate(segments):
            # the samples in [t0, t1) (the last segment's up to t1 + 1e-9): a slice, as
            # the sample times rise
            last = i == len(segments) - 1
            a = int(np.searchsorted(times, seg.t0, side="left"))
            if last:
                b = int(np.searchsorted(times, seg.t1 + 1e-9, side="right"))
            else:
                b = int(np.searchsorted(times, seg.t1, side="left"))
            if b > a:
                states[:, a:b] = seg.sol(np.clip(times[a:b], seg.t0, seg.t1))
        if not segments:
            times = np.array([0.0])
            y0 = scn.initial
            start = self.plant.initial_state(y0.s_m, y0.s_dot_mps, y0.q_rad, y0.q_dot_radps)
            states = np.array(start)[:, None]
        series = self.derived_series(times, states)
        metrics = compute_metrics(series, end_reason)
        from atn_viz.sim.ride_comfort import WEIGHTED_SERIES, comfort

        if window is None:  # the comfort indices weigh the whole run
            metrics["comfort"], weighted = comfort(series, scn.guideway)
        else:  # a streamed chunk: the run's indices come with its end
            metrics["comfort"] = None
            weighted = {k: np.full(times.shape, np.nan) for k in WEIGHTED_SERIES}
        series.update(weighted)
        return SimulationResult(
            name=scn.name,
            series=series,
            metrics=metrics,
            end_reason=end_reason,
            curvature_jumps=self.track.curvature_jumps > 0,
        )

    def derived_series(self, t: Array, states: Array) -> dict[str, Array]:
        """Every output column at sample times ``t`` for states ``[s, q, ṡ, q̇]`` (4, n), or a
        suspended plant's (10, n) (:data:`~atn_viz.dynamics.suspended.STATE`)."""
        scn, v = self.scenario, self.scenario.vehicle
        s, q, s_dot, q_dot = states[:4]
        susp = self.plant.suspension
        if self.engine == "compiled":  # one compiled pass over the samples
            from atn_viz.sim import compiled

            if self._model is None:
                self._model = compiled.model_of(self)
            applied = np.zeros((2, 0))
            if self.sampler is not None:
                applied = np.ascontiguousarray(self.sampler.applied_at(t))
            (s_dd, q_dd, F_P, T_A, s_ref, q_ref, x, y, z_B, *cabin) = compiled.outputs_at(
                self._model, t, np.ascontiguousarray(states), applied
            )
        else:
            local = wrap_stations(s, self.track.length_m, self.track.closed)
            position, rows, k, dk = self.track.components(local)
            model_frame = None
            if self.model_track is not None:
                mt = self.model_track
                mfr = mt.evaluate(wrap_stations(s, mt.length_m, mt.closed))
                model_frame = _components(mfr)
            F_P, T_A, s_ref, q_ref = self.inputs(t, s, s_dot, q, q_dot, rows, k, dk, model_frame)
            F_P = np.broadcast_to(F_P, t.shape).astype(float)
            T_A = np.broadcast_to(T_A, t.shape).astype(float)
            if self.sampler is not None:  # the held inputs, not the law at the true state
                F_P, T_A = self.sampler.applied_at(t)
            wind = wind_series(scn.winds, t)
            wind_l = (wind[0], wind[1], wind[2])
            x, y, z_B = position[:, 0].copy(), position[:, 1].copy(), position[:, 2].copy()
            if susp is None:
                s_dd, q_dd = self.plant.accelerations(
                    s, rows, k, dk, s_dot, q, q_dot, F_P, T_A, wind_l
                )
                s_dd, q_dd = np.asarray(s_dd, dtype=float), np.asarray(q_dd, dtype=float)
                numbers = (v.bogie_mass_kg, v.cabin_mass_kg, v.arm_length_m, v.gravity_mps2)
                cabin = cabin_outputs(
                    rows, k, dk, z_B, s_dot, np.cos(q), np.sin(q), q_dot, s_dd, q_dd, numbers
                )
            else:
                acc = self.plant.suspended_accelerations(rows, k, dk, states, F_P, T_A, wind_l)
                s_dd, q_dd = np.asarray(acc[0], dtype=float), np.asarray(acc[1], dtype=float)
                cabin = suspended_cabin_outputs(
                    rows, k, dk, z_B, states, acc, self.plant.parameters, susp
                )
        lateral, vertical, longitudinal, energy, h_reaction, v_reaction, roll_rate = cabin
        l_c = v.arm_length_m
        gradient = (lambda x: np.gradient(x, t)) if t.size > 2 else (lambda x: 0.0 * x)
        series = {
            "t_s": t,
            "s_m": s,
            "s_dot_mps": s_dot,
            "s_ddot_mps2": s_dd,
            "jerk_mps3": gradient(s_dd),
            "q_rad": q,
            "q_dot_radps": q_dot,
            "q_ref_rad": np.asarray(q_ref, dtype=float) + 0 * t,
            "s_ref_m": np.asarray(s_ref, dtype=float) + 0 * t,
            "F_P_N": F_P,
            "T_A_Nm": T_A,
            "P_bogie_W": F_P * s_dot,
            "P_tilt_W": T_A * q_dot,
            "lateral_mps2": lateral,
            "vertical_mps2": vertical,
            "longitudinal_mps2": longitudinal,
            "energy_J": energy,
            "x_m": x,
            "y_m": y,
            "z_m": z_B,
            "tilt_accel_mps2": l_c * q_dd,
            "tilt_jerk_mps3": l_c * gradient(q_dd),
            "horizontal_reaction_mps2": h_reaction,
            "vertical_reaction_mps2": v_reaction,
        }
        series["tracking_error_m"] = series["s_ref_m"] - s
        # the cabin's roll velocity in the world: its tilt rate and the guideway's twist
        series["cabin_roll_rate_radps"] = roll_rate
        # the reference speed (the plan, on a planned profile) beside what the vehicle did
        if scn.profile is not None:
            from atn_viz.control.profile import reference

            series["s_dot_ref_mps"] = np.asarray(reference(scn.profile, t)[1], dtype=float)
        else:
            series["s_dot_ref_mps"] = np.full(t.shape, np.nan)
        series["tilt_error_rad"] = series["q_ref_rad"] - q
        # the suspension's states (docs/model.md, "Suspension"); rigid: the cabin rolls with q
        zero = np.zeros(t.shape)
        parts = (s, q, s_dot, q_dot, q, q_dot, zero, zero, zero, zero)
        if susp is not None:
            parts = state_parts(states, susp)
        series["pitch_rad"] = np.asarray(parts[6], dtype=float).copy()
        series["pitch_dot_radps"] = np.asarray(parts[7], dtype=float).copy()
        series["bounce_m"] = np.asarray(parts[8], dtype=float).copy()
        series["cabin_roll_rad"] = np.asarray(parts[4], dtype=float).copy()
        series.update(self.controller_view(t, series))
        return series

    def controller_view(self, t: Array, series: dict[str, Array]) -> dict[str, Array]:
        """What the controller measured and estimated (:data:`~atn_viz.sim.result.VIEW_COLUMNS`)
        at times ``t``: a sampled controller's readings and estimates held from each sample
        to the next; the continuous controller's are the state itself; open loop: NaN."""
        names = ("s_m", "s_dot_mps", "q_rad", "q_dot_radps")
        out: dict[str, Array] = {}
        sp = self.sampler
        for which, values in (
            ("measured", None if sp is None else sp.seen),
            ("estimated", None if sp is None else sp.est),
        ):
            if sp is not None and values is not None:
                taken = int(
                    np.count_nonzero(sp.B[: int(sp.S[sampling.NEXT]), 1] == sampling.SAMPLE)
                )
                held = sampling.held_view(sp.t_samples[:taken], values[:taken], t)
                for j, name in enumerate(names):
                    out[f"{which}_{name}"] = held[:, j].copy()
            else:
                for name in names:
                    out[f"{which}_{name}"] = (
                        series[name].copy()
                        if self.scenario.controller is not None
                        else np.full(t.shape, np.nan)
                    )
        return out


class _Lookup:
    """Frame rows, ``k`` and ``dk`` at any station (a number or an array), wrapped or clipped."""

    def __init__(self, track: Track):
        self.track = track

    def __call__(self, s: Any) -> tuple[Rows, Vec, Vec]:
        t = self.track
        if np.ndim(s) == 0:
            st = t.station(wrap_station(float(s), t.length_m, t.closed))
            return st.rows, st.k, st.dk
        return _components(t.evaluate(wrap_stations(s, t.length_m, t.closed)))


def _components(fr: Frames) -> tuple[Rows, Vec, Vec]:
    R, k, dk = fr.R, fr.k_1pm, fr.dk_ds_1pm2
    Sx, Sy, Sz = R[:, 0], R[:, 1], R[:, 2]
    rows: Rows = (
        (Sx[:, 0], Sx[:, 1], Sx[:, 2]),
        (Sy[:, 0], Sy[:, 1], Sy[:, 2]),
        (Sz[:, 0], Sz[:, 1], Sz[:, 2]),
    )
    return rows, (k[:, 0], k[:, 1], k[:, 2]), (dk[:, 0], dk[:, 1], dk[:, 2])


def _crossing(level: float, direction: int) -> Callable[[float, Array], float]:
    def event(t: float, y: Array) -> float:
        return float(y[0] - level)

    event.terminal = True  # type: ignore[attr-defined]
    event.direction = direction  # type: ignore[attr-defined]
    return event


def _diverged(t: float, y: Array) -> float:
    return float(min(MAX_SPEED_MPS - abs(y[2]), MAX_TILT_RATE_RADPS - abs(y[3])))


_diverged.terminal = True  # type: ignore[attr-defined]


def simulate(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> SimulationResult:
    """Run a scenario and return its :class:`SimulationResult`."""
    return Simulation(scenario).run(progress)
