"""The paper's Kalman filter (section 4.3) on the star field's translation, with filterpy."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import FilterState, TranslationEstimate
from ultrafine.blocks.messages.stage import StageCommand, StageState
from ultrafine.blocks.messages.stage_history import position_seen, reports_for
from ultrafine.blocks.sensor import SENSOR
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param, ParamError

START_VELOCITY_VAR_PX2_S2 = 100.0  # the velocity's variance when the filter (re)starts


class TranslationKalmanFilter(Block):
    """State [px py vx vy], F constant velocity over the time between measurements,
    u = the image shift the stage commands asked for since the last update (B = I on the
    position: filterpy ignores u unless B is set, so it is). Q: white acceleration noise;
    R: the tracker's covariance when it gives one (else ``r_px``). A measurement whose
    innovation is beyond ``gate_chi2`` (Mahalanobis, 2 dof) is refused and counted as an
    outlier; ``maneuver_after`` refusals in a row are taken as a manoeuvre (velocity
    uncertainty opened, measurement used); after ``reset_after`` the filter restarts from
    the measurement. Refusals are counted as independent measurements: estimates less than
    one event window (``stage_window_ms``) apart share most of their events, and at 500 Hz
    with 200 ms windows two refusals 2 ms apart (a sparse window's one-sided centroids) were
    taken for a manoeuvre that set 19 px/s, then 49: 25 arcsec for 400 ms. Refusals of
    estimates from few of the map's stars (``maneuver_min_fraction``) make no manoeuvre.
    R is raised to what the innovations show (``adapt_rate``). After the
    tracker lost the field (state ``lost``) the first measurement back restarts the position
    there, and for one event window the measurements move the position only, the velocity
    kept as it coasted (``restart_when_lost``): the first windows back share most of their
    events, and taken as a manoeuvre their differences set 19-58 px/s after 0.8 s without
    stars, which the loop ran away on. The velocity kept is a trajectory's own; set to rest
    instead, it cost the paper's 10 Hz stepper loop up to 3 arcsec on the square.
    """

    measurement = Input(TranslationEstimate, doc="tracker output")
    command = Input(
        StageCommand, doc="stage targets (closed loop); none in open loop", required=False, keep=64
    )
    stage = Input(
        StageState,
        doc="the stage's actual position: when wired, u is the motion it achieved, not the "
        "one commanded",
        required=False,
        keep=512,
    )
    state = Output(FilterState, doc="filtered position, velocity and covariance")
    q_px_s2 = Param(
        20.0, doc="process noise: white acceleration spectral density", unit="px^2/s^3", gt=0
    )
    r_px = Param(0.2, doc="measurement noise when the tracker gives no covariance", unit="px", gt=0)
    use_tracker_cov = Param(True, doc="use the tracker's covariance as R")
    gate_chi2 = Param(16.0, doc="innovation gate (chi-square, 2 dof; 16 ~ 99.97 %)", gt=0)
    maneuver_after = Param(
        2,
        doc="refused measurements in a row that mean a manoeuvre: "
        "the velocity uncertainty is opened and the measurement used",
        min=1,
    )
    maneuver_min_fraction = Param(
        0.5,
        doc="a refused estimate counts towards a manoeuvre only if it matched at least this "
        "fraction of the tracker's map stars (fewer: an outlier, however many in a row)",
        min=0,
        max=1,
    )
    maneuver_px_s = Param(20.0, doc="velocity change allowed for at a manoeuvre", unit="px/s", gt=0)
    reset_after = Param(6, doc="refused measurements in a row before restarting", min=1)
    restart_when_lost = Param(
        True,
        doc="the first measurement after the tracker lost the field restarts the position, "
        "and for one event window the measurements move the position only",
    )
    adapt_rate = Param(
        0.05, doc="rate of the innovation average that raises R (0: off)", min=0, max=1
    )
    pitch_um = Param(SENSOR.pitch_um, doc="pixel pitch: stage um to image px", unit="um", gt=0)
    stage_window_ms = Param(
        0.0,
        doc="the stage position an estimate saw is its mean over this window centred on the "
        "estimate's time (its event window; 0: the position at that time)",
        unit="ms",
        min=0,
    )

    @classmethod
    def check_params(cls, values: dict) -> None:
        # refusals below maneuver_after return before the reset is looked at: a smaller
        # reset_after would never restart the filter
        if values["reset_after"] < values["maneuver_after"]:
            raise ParamError("reset_after must be at least maneuver_after")

    def start(self) -> None:
        self.stage.keep_at_least(reports_for(self.stage_window_ms))
        # imported here: filterpy pulls in scipy (0.6 s), which graph checks do not need
        from filterpy.kalman import KalmanFilter as FilterPyKF

        kf = FilterPyKF(dim_x=4, dim_z=2, dim_u=2)
        kf.H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
        kf.B = np.array([[1.0, 0], [0, 1.0], [0, 0], [0, 0]])
        self.kf = kf
        self.t_us: int | None = None
        self.origin: int | None = None
        self.origin_window = (0, 0)
        self.gated_in_row = self.gated_total = self.updates = self.restarts = 0
        self._first_refused_us = 0  # the time of the row's first refusal
        self._cmd_applied = np.zeros(2)  # stage target (um) already fed to the filter
        self._stage_applied = np.zeros(2)  # stage position (um) already fed to the filter
        self._innovations = np.zeros((2, 2))
        self._lost = False  # the tracker lost the field since the last valid measurement
        self._period_us = 0  # the time between the last two valid measurements
        self._hold_until_us = 0  # after a restart, the velocity is kept as it is until then

    def _reset(self, z: np.ndarray, r: np.ndarray, m: TranslationEstimate) -> None:
        self.kf.x = np.array([z[0], z[1], 0.0, 0.0])
        v = START_VELOCITY_VAR_PX2_S2
        self.kf.P = np.diag([r[0, 0], r[1, 1], v, v])
        self.origin = m.origin_t_us
        self.origin_window = (m.origin_start_us, m.origin_end_us)
        self._start_at(m)

    def _start_at(self, m: TranslationEstimate) -> None:
        """What a reset and a restart share: the filter's time and the stage motion it has
        taken are the measurement's, and no refusals are pending."""
        if self.stage.history:
            self._stage_applied = self._stage_seen(m.t_us)
        self.t_us = m.t_us
        self.gated_in_row = 0

    def _control(self, t_us: int) -> np.ndarray:
        """Image shift (px) the stage made since the last update: from its reported
        position when wired (a slow or saturated stage lags its commands), else from the
        targets commanded."""
        if self.stage.history:
            now = self._stage_seen(t_us)
            u = -(now - self._stage_applied) / self.pitch_um  # stage +d moves the image -d
            self._stage_applied = now
            return u
        latest = self.command.latest
        if latest is None:
            return np.zeros(2)
        target = np.array([latest.x_um, latest.y_um])
        u = -(target - self._cmd_applied) / self.pitch_um  # stage +d moves the image -d
        self._cmd_applied = target
        return u

    def _stage_seen(self, t_us: int) -> np.ndarray:
        return position_seen(self.stage.history, t_us, self.stage_window_ms, np.zeros(2))

    def _hold_us(self) -> int:
        """How long a restarted filter keeps its velocity: one event window (the first
        windows back share most of their events and are lopsided in time: their differences
        are no velocity), or three measurement periods."""
        return int(max(self.stage_window_ms * 1e3, 3 * self._period_us))

    def _restart_at(self, z: np.ndarray, r: np.ndarray, m: TranslationEstimate) -> None:
        """The field found again: the position restarts at the measurement, the velocity
        it coasted on is kept (a trajectory's own)."""
        self.kf.x[:2] = z
        self.kf.P[:2, :2] = r
        self.kf.P[:2, 2:] = self.kf.P[2:, :2] = 0.0
        # as uncertain as a fresh start's: the position follows the first windows back
        self.kf.P[2:, 2:] = np.maximum(self.kf.P[2:, 2:], np.eye(2) * START_VELOCITY_VAR_PX2_S2)
        self._start_at(m)

    def _position_update(self, z: np.ndarray, r: np.ndarray) -> None:
        """A measurement that moves the position only: the velocity stays as it is."""
        kf = self.kf
        s = kf.P[:2, :2] + r
        gain = kf.P[:2, :2] @ np.linalg.inv(s)
        kf.x[:2] = kf.x[:2] + gain @ (z - kf.x[:2])
        kf.P[:2, :2] = (np.eye(2) - gain) @ kf.P[:2, :2]
        kf.P[:2, 2:] = kf.P[2:, :2] = 0.0

    @on(measurement)
    def update(self, m: TranslationEstimate) -> None:
        if not m.valid:
            self._lost |= m.state == "lost"
            self._publish(m, valid=False, gated=False)
            return
        restart = (  # a new map (another origin) starts afresh instead
            self._lost and self.restart_when_lost and m.origin_t_us == self.origin
        )
        if restart and self._weak(m) and self._refuse_weak_restart(m):
            self._publish(m, valid=True, gated=True)
            return
        self._lost = False
        z = np.array([m.x_px, m.y_px])
        r = (
            m.cov_px2
            if self.use_tracker_cov and m.cov_px2 is not None and np.all(np.isfinite(m.cov_px2))
            else np.eye(2) * self.r_px**2
        )
        if self.t_us is None or m.origin_t_us != self.origin or restart:
            if restart:
                self.restarts += 1
                self._hold_until_us = m.t_us + self._hold_us()
                self._restart_at(z, r, m)
            else:
                self._reset(z, r, m)
            self._publish(m, valid=True, gated=False)
            return
        dt = max((m.t_us - self.t_us) / 1e6, 0.0)
        self._period_us = m.t_us - self.t_us
        self._predict(dt, self._control(m.t_us))
        self.t_us = m.t_us
        if m.t_us < self._hold_until_us:
            self._position_update(z, r)
            self._publish(m, valid=True, gated=False)
            return
        y = z - self.kf.H @ self.kf.x
        hph = self.kf.H @ self.kf.P @ self.kf.H.T
        r = self._adapted_r(r, hph)
        if float(y @ np.linalg.solve(hph + r, y)) > self.gate_chi2:
            refused = self._count_refusal(m)
            if refused < self.maneuver_after or (self._weak(m) and refused < self.reset_after):
                self._publish(m, valid=True, gated=True)  # an outlier: refused
                return
            if refused >= self.reset_after:
                self._reset(z, r, m)
                self._publish(m, valid=True, gated=True)
                return
            # several refusals in a row are a manoeuvre, not outliers: open up the velocity
            self.kf.P[2:, 2:] += np.eye(2) * (self.maneuver_px_s**2)
        else:
            self.gated_in_row = 0
        self._innovations = (1 - self.adapt_rate) * self._innovations + self.adapt_rate * np.outer(
            y, y
        )
        self.kf.update(z, R=r)
        self.updates += 1
        self._publish(m, valid=True, gated=False)

    def _refuse_weak_restart(self, m: TranslationEstimate) -> bool:
        """Whether a weak first estimate after a loss is refused, counted as a refusal: the
        field's events stop for 0.4 s now and then on the realistic exposure, and the first
        estimate back matched 3 of 15 stars 1.3-2.3 px off; restarted there, the loop took a
        15 arcsec spike (300 s, seed 1, at 84.6 s). After ``reset_after`` refusals (in event
        windows) the filter restarts anyway: a quiet field's estimates may all be weak."""
        return self._count_refusal(m) < self.reset_after

    def _count_refusal(self, m: TranslationEstimate) -> int:
        """Count ``m`` as refused; the refusals in a row so far (:meth:`_refusals`)."""
        window_end_us = m.t_end_us or m.t_us  # on the batcher's grid: exact spacing
        if self.gated_in_row == 0:
            self._first_refused_us = window_end_us
        self.gated_in_row += 1
        self.gated_total += 1
        return self._refusals(window_end_us)

    def _weak(self, m: TranslationEstimate) -> bool:
        """An estimate from few of the map's stars: a quiet field's sparse windows give a few
        centroids of one edge of each star, which agree on a place 1.5-2.7 px off. Two in a
        row taken for a manoeuvre set 23 px/s, and the 10 Hz stepper's circle at 1e-9 left
        its 10 arcsec band for a second (seed 1)."""
        return m.map_stars > 0 and m.inliers < self.maneuver_min_fraction * m.map_stars

    def _refusals(self, t_us: int) -> int:
        """The refusals in a row as independent measurements: one per event window their
        windows' ends span, at most one each (windows that tile, or none given: every
        refusal)."""
        window_us = self.stage_window_ms * 1e3
        if window_us <= 0:
            return self.gated_in_row
        return min(self.gated_in_row, int((t_us - self._first_refused_us) // window_us) + 1)

    def _adapted_r(self, r: np.ndarray, hph: np.ndarray) -> np.ndarray:
        """R raised to what the innovations show (covariance matching): the tracker's own
        covariance sees how well stars agree, not how the whole field jitters."""
        if self.adapt_rate == 0 or self.updates < 5:
            return r
        extra = np.diag(np.maximum(np.diag(self._innovations - hph), 0.0))
        return np.maximum(r, extra)

    def _predict(self, dt: float, u: np.ndarray) -> None:
        self.kf.F = np.array([[1.0, 0, dt, 0], [0, 1.0, 0, dt], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
        q = self.q_px_s2
        qa = np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]) * q
        Q = np.zeros((4, 4))
        Q[np.ix_([0, 2], [0, 2])] = qa
        Q[np.ix_([1, 3], [1, 3])] = qa
        self.kf.predict(u=u, Q=Q)

    def _publish(self, m: TranslationEstimate, valid: bool, gated: bool) -> None:
        x = self.kf.x if self.t_us is not None else np.zeros(4)
        self.state.publish(
            FilterState(
                t_us=m.t_us,
                valid=valid and self.t_us is not None,
                x_px=float(x[0]),
                y_px=float(x[1]),
                cov_px2=self.kf.P[:2, :2].copy(),
                state=m.state,
                origin_t_us=self.origin or 0,
                origin_start_us=self.origin_window[0],
                origin_end_us=self.origin_window[1],
                inliers=m.inliers,
                residual_px=m.residual_px,
                detections=m.detections,
                map_stars=m.map_stars,
                t_end_us=m.t_end_us,
                vx_px_s=float(x[2]),
                vy_px_s=float(x[3]),
                state_cov=self.kf.P.copy(),
                gated=gated,
                gated_total=self.gated_total,
            )
        )

    def stop(self) -> None:
        self.metric(f"{self.name}_gated", self.gated_total)
        self.metric(f"{self.name}_restarts", self.restarts)
