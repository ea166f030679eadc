"""The simulator: plant, autopilot, guidance, environment, faults and sensors, stepped in time.

``Simulator(scenario, seed).run()`` yields the plain samples of :mod:`rudder_fd.samples` in
time order, as the vehicle's sensors would publish them:

* AHRS: attitude, body rates and specific force with white noise and a constant bias per run;
* DVL: body velocity over ground, noise ``sigma = fraction * speed + floor``, and dropouts
  (loss of bottom lock) that start at random and last an exponentially distributed time;
* propeller shaft speed with noise; fin commands exactly as the autopilot sent them;
* fin servo currents with noise (idle + hinge load + speed + start transient, stall when jammed);
* ground truth (pose, velocity, actual blade angles), not a sensor, for evaluation.

The physics runs at :data:`PHYSICS_HZ`; every topic's rate is rounded to a whole number of
physics steps. The autopilot runs at the rudder-command rate. One seed gives one run,
sample for sample.
"""
from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from rudder_fd import __version__
from rudder_fd.fins import FINS
from rudder_fd.samples import (AhrsSample, DvlSample, FinCommandSample, FinCurrentSample,
                               PropellerSample, Sample, TruthSample)
from rudder_fd.sim import dynamics as dyn
from rudder_fd.sim.autopilot import Autopilot, Measurement, cruise_shaft_speed, wrap_angle
from rudder_fd.sim.environment import CurrentModel, make_waves
from rudder_fd.sim.guidance import Guidance
from rudder_fd.sim.scenario import FaultSpec, FaultType, Scenario
from rudder_fd.sim.vehicle import Vehicle, load_vehicle
from rudder_fd.vehicle import G

PHYSICS_HZ = 100.0
DT = 1.0 / PHYSICS_HZ


def step_time(step: int) -> float:
    """Time (s) of physics step ``step``; one expression so equal instants compare equal."""
    return step / PHYSICS_HZ


def period_steps(rate_hz: float) -> int:
    """A topic's rate as a whole number of physics steps between messages (>= 1)."""
    return max(1, round(PHYSICS_HZ / rate_hz))


class Simulator:
    """One run of one scenario.

    Parameters
    ----------
    scenario : the validated scenario (mission, environment, faults, rates)
    seed : seed of every random draw of the run (noise, biases, dropouts, waves, current)
    vehicle : overrides the scenario's vehicle (default: ``load_vehicle(scenario.vehicle)``)
    """

    def __init__(self, scenario: Scenario, seed: int, vehicle: Vehicle | None = None) -> None:
        self.scenario = scenario
        self.seed = seed
        vehicle = vehicle if vehicle is not None else load_vehicle(scenario.vehicle)
        if scenario.roll_control is not None:
            vehicle = vehicle.with_roll_control(scenario.roll_control)
        self.vehicle = vehicle
        self.plant = dyn.Plant(self.vehicle)
        rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(7)]
        self._rng_ahrs, self._rng_dvl, self._rng_prop, self._rng_cur, self._rng_nav = rngs[2:]
        self.waves = make_waves(scenario.environment, rngs[0])
        self.current = CurrentModel(scenario.environment, rngs[1])
        s = self.vehicle.sensors
        d2r = math.radians
        self._att_bias = self._rng_ahrs.normal(0.0, 1.0, 3) * np.array(
            [d2r(s.ahrs_attitude_bias_deg)] * 2 + [d2r(s.ahrs_heading_bias_deg)])
        self._att_sigma = np.array([d2r(s.ahrs_attitude_noise_deg)] * 2 + [d2r(s.ahrs_heading_noise_deg)])
        self._gyro_bias = self._rng_ahrs.normal(0.0, d2r(s.ahrs_gyro_bias_deg_s), 3)
        self._acc_bias = self._rng_ahrs.normal(0.0, s.ahrs_accel_bias_mps2, 3)
        r = scenario.rates
        self._p_ahrs = period_steps(r.ahrs_hz)
        self._p_dvl = period_steps(r.dvl_hz)
        self._p_prop = period_steps(r.thruster_hz)
        self._p_cmd = period_steps(r.rudder_command_hz)
        self._p_cur = period_steps(r.rudder_current_hz)
        self._p_truth = period_steps(r.truth_hz)
        self._dvl_drop_left = 0
        self.fault_log: list[dict[str, Any]] = [dict(f.to_truth()) for f in scenario.faults]
        self.n_dvl_dropped = 0

    # -- public -------------------------------------------------------------------------
    def run(self) -> Iterator[Sample]:
        """Simulate the whole scenario, yielding samples in time order."""
        sc, pl, veh = self.scenario, self.plant, self.vehicle
        n_total = round(sc.duration_s * PHYSICS_HZ)
        mission = sc.mission
        autopilot = Autopilot(veh)
        guidance = Guidance(mission, veh.autopilot.los_lookahead_m)
        x = np.zeros(dyn.N_STATE)
        x[2] = sc.start_depth_m if sc.start_depth_m is not None else mission.depth_m
        x[5] = math.radians(mission.heading_deg)
        x[6] = mission.speed_mps
        x[dyn.IX_N] = cruise_shaft_speed(veh, mission.speed_mps)
        spike = np.zeros(4)
        f_offset, f_lift, f_drag, f_jam = np.zeros(4), np.ones(4), np.ones(4), np.zeros(4)
        onsets = sorted((round(f.onset_s * PHYSICS_HZ), i) for i, f in enumerate(sc.faults))
        out = np.empty((self._p_cmd, dyn.N_COLS))
        tick_dt = self._p_cmd * DT
        w = self.waves
        meas = Measurement(0.0, 0.0, x[5], 0.0, 0.0, 0.0, x[2], x[6])
        last_u = x[6]
        step = 0
        while step < n_total:
            t = step_time(step)
            ref = guidance.reference(t, x[0], x[1])
            cmd, n_cmd = autopilot.step(meas, ref, tick_dt)
            yield FinCommandSample(t, tuple(cmd.tolist()))
            n = min(self._p_cmd, n_total - step)
            current = self.current.velocity(t)
            done = 0
            while done < n:
                while onsets and onsets[0][0] <= step + done:
                    _, i = onsets.pop(0)
                    self._activate(sc.faults[i], i, x, f_offset, f_lift, f_drag, f_jam)
                chunk = n - done
                if onsets and onsets[0][0] < step + n:
                    chunk = onsets[0][0] - (step + done)
                dyn.advance(x, spike, (step + done) * DT, DT, chunk, cmd, n_cmd, pl.m_inv, pl.m_rb,
                            pl.m_a, pl.params, pl.fin_r, pl.fin_t, f_offset, f_lift, f_drag, f_jam,
                            current, w.amplitude, w.omega, w.wavenumber, w.direction, w.phase,
                            out[done:done + chunk])
                done += chunk
            if not np.all(np.isfinite(x)):
                raise FloatingPointError(f'simulation diverged at t = {t:.2f} s')
            for sample in self._sense(out[:n], step + 1):
                if isinstance(sample, AhrsSample):
                    depth = out[n - 1, dyn.C_X + 2] + self._rng_nav.normal(0.0, veh.sensors.depth_noise_m)
                    meas = Measurement(sample.roll, sample.pitch, sample.yaw, sample.p, sample.q,
                                       sample.r, depth, last_u)
                elif isinstance(sample, DvlSample):
                    last_u = sample.u
                    meas = Measurement(meas.roll, meas.pitch, meas.yaw, meas.p, meas.q, meas.r,
                                       meas.depth, last_u)
                yield sample
            step += n

    def truth(self) -> dict[str, Any]:
        """Ground truth for ``truth.json``: scenario, seed, vehicle and every fault (after run())."""
        return {
            'generator': f'rudder_fd {__version__} simulate',
            'scenario': self.scenario.to_dict(),
            'seed': self.seed,
            'vehicle': self.vehicle.name,
            'roll_control': self.vehicle.autopilot.controls_roll,
            'duration_s': self.scenario.duration_s,
            'physics_hz': PHYSICS_HZ,
            'faults': self.fault_log,
            'dvl_dropped_samples': self.n_dvl_dropped,
        }

    # -- internals ----------------------------------------------------------------------
    def _activate(self, fault: FaultSpec, index: int, x: np.ndarray, f_offset: np.ndarray,
                  f_lift: np.ndarray, f_drag: np.ndarray, f_jam: np.ndarray) -> None:
        i = FINS.index(fault.fin)
        if fault.type is FaultType.DEFLECTION:
            f_offset[i] = math.radians(fault.offset_deg)
        elif fault.type is FaultType.BLADE_OFF:
            f_lift[i] = 0.0
            f_drag[i] = 0.0
        elif fault.type is FaultType.JAM:
            f_jam[i] = 1.0
            self.fault_log[index]['jam_angle_deg'] = math.degrees(x[dyn.IX_SERVO + i])
        else:
            f_lift[i] = 1.0 - fault.loss

    def _sense(self, rows: np.ndarray, first_step: int) -> list[Sample]:
        """Sensor samples due within ``rows`` (physics steps first_step ... first_step + len - 1)."""
        steps = first_step + np.arange(rows.shape[0])
        sens = self.vehicle.sensors
        found: list[tuple[float, int, Sample]] = []

        def due(period: int):
            for k in np.flatnonzero(steps % period == 0):
                yield rows[k], step_time(int(steps[k]))

        for row, t in due(self._p_ahrs):
            found.append((t, 0, self._ahrs(row, t)))
        for row, t in due(self._p_dvl):
            dvl = self._dvl(row, t)
            if dvl is not None:
                found.append((t, 1, dvl))
        for row, t in due(self._p_prop):
            n = row[dyn.C_X + dyn.IX_N] + self._rng_prop.normal(0.0, sens.propeller_noise_rps)
            found.append((t, 2, PropellerSample(t, float(n))))
        for row, t in due(self._p_cur):
            amps = row[dyn.C_CURRENT:dyn.C_CURRENT + 4] + self._rng_cur.normal(0.0, sens.current_noise_a, 4)
            found.append((t, 3, FinCurrentSample(t, tuple(np.maximum(amps, 0.0).tolist()))))
        for row, t in due(self._p_truth):
            found.append((t, 4, truth_sample(row, t)))
        found.sort(key=lambda item: (item[0], item[1]))
        return [s for _, _, s in found]

    def _ahrs(self, row: np.ndarray, t: float) -> AhrsSample:
        x = row[dyn.C_X:dyn.C_X + dyn.N_STATE]
        phi, theta = x[3], x[4]
        u, v, w, p, q, r = x[6:12]
        a = row[dyn.C_NUDOT:dyn.C_NUDOT + 3]
        # specific force f = v_dot + omega x v - R^T (0, 0, g)
        f = np.array([a[0] + q * w - r * v + G * math.sin(theta),
                      a[1] + r * u - p * w - G * math.cos(theta) * math.sin(phi),
                      a[2] + p * v - q * u - G * math.cos(theta) * math.cos(phi)])
        rng, s = self._rng_ahrs, self.vehicle.sensors
        noise = rng.standard_normal(9)
        att = x[3:6] + self._att_bias + self._att_sigma * noise[:3]
        rates = x[9:12] + self._gyro_bias + math.radians(s.ahrs_gyro_noise_deg_s) * noise[3:6]
        f = f + self._acc_bias + s.ahrs_accel_noise_mps2 * noise[6:9]
        return AhrsSample(t, float(att[0]), float(att[1]), wrap_angle(float(att[2])),
                          float(rates[0]), float(rates[1]), float(rates[2]),
                          float(f[0]), float(f[1]), float(f[2]))

    def _dvl(self, row: np.ndarray, t: float) -> DvlSample | None:
        s, rng = self.vehicle.sensors, self._rng_dvl
        if self._dvl_drop_left > 0:
            self._dvl_drop_left -= 1
            self.n_dvl_dropped += 1
            return None
        if rng.random() < s.dvl_dropout_start_prob:
            mean_samples = s.dvl_dropout_mean_s * PHYSICS_HZ / self._p_dvl
            self._dvl_drop_left = max(0, int(rng.exponential(mean_samples)) - 1)
            self.n_dvl_dropped += 1
            return None
        vel = row[dyn.C_X + 6:dyn.C_X + 9]
        sigma = s.dvl_noise_fraction * float(np.linalg.norm(vel)) + s.dvl_noise_floor_mps
        vel = vel + sigma * rng.standard_normal(3)
        return DvlSample(t, float(vel[0]), float(vel[1]), float(vel[2]))


def truth_sample(row: np.ndarray, t: float) -> TruthSample:
    """Ground truth at time ``t`` from one output row of :func:`rudder_fd.sim.dynamics.advance`."""
    x = row[dyn.C_X:dyn.C_X + dyn.N_STATE].tolist()
    return TruthSample(t, x[0], x[1], x[2], x[3], x[4], wrap_angle(x[5]),
                       x[6], x[7], x[8], x[9], x[10], x[11],
                       tuple(row[dyn.C_BLADE:dyn.C_BLADE + 4].tolist()))
