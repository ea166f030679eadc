"""Simulate a scenario straight into a rosbag2 bag (what ``rudder-fd simulate`` does)."""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

from msg_adapters.convert import Sigmas
from rudder_fd.bag.writer import BagWriter
from rudder_fd.sim.scenario import Scenario
from rudder_fd.sim.simulator import Simulator
from rudder_fd.sim.vehicle import Vehicle, load_vehicle


@dataclass(frozen=True)
class RunSummary:
    """What one simulation wrote: bag path, sample count, simulated and wall time (s)."""

    out_dir: Path
    samples: int
    sim_seconds: float
    wall_seconds: float

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second, bag writing included."""
        return self.sim_seconds / max(self.wall_seconds, 1e-9)


def message_sigmas(vehicle: Vehicle, speed_mps: float) -> Sigmas:
    """Covariances the messages carry: the vehicle's sensor noise and bias (1 sigma, combined).

    The DVL's sigma grows with speed; messages carry its value at ``speed_mps``.
    """
    s = vehicle.sensors
    return Sigmas(
        orientation=math.radians(math.hypot(s.ahrs_attitude_noise_deg, s.ahrs_attitude_bias_deg)),
        angular_velocity=math.radians(math.hypot(s.ahrs_gyro_noise_deg_s, s.ahrs_gyro_bias_deg_s)),
        linear_acceleration=math.hypot(s.ahrs_accel_noise_mps2, s.ahrs_accel_bias_mps2),
        dvl_velocity=s.dvl_noise_fraction * speed_mps + s.dvl_noise_floor_mps)


def simulate_to_bag(scenario: Scenario, seed: int, out_dir: Path, *, storage: str = 'mcap',
                    overwrite: bool = False, vehicle: Vehicle | None = None) -> RunSummary:
    """Run ``scenario`` with ``seed`` and write every sample into the bag ``out_dir``.

    Everything that can be checked is checked before the first message is written (vehicle
    file, storage, existing output); on any error the partial bag is deleted, so either a
    complete bag with ``truth.json`` appears at ``out_dir`` or nothing does.
    """
    start = time.perf_counter()
    vehicle = vehicle if vehicle is not None else load_vehicle(scenario.vehicle)
    sim = Simulator(scenario, seed, vehicle)
    count = 0
    with BagWriter(Path(out_dir), dataclasses.asdict(scenario.topics), storage=storage,
                   overwrite=overwrite, sigmas=message_sigmas(vehicle, scenario.mission.speed_mps)) as bag:
        write = bag.write
        for sample in sim.run():
            write(sample)
            count += 1
        truth = sim.truth()
        truth['storage'] = storage
        truth['start_time_ns'] = bag.start_ns
        truth['topics'] = dataclasses.asdict(scenario.topics)
        bag.finish(truth)
    return RunSummary(Path(out_dir), count, scenario.duration_s, time.perf_counter() - start)
