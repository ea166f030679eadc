"""Scenarios of the simulator: mission, environment, faults, topic rates and names.

A scenario is pure data. It says what the vehicle is asked to do (:class:`Mission`), in
what water (:class:`Environment`), which fins fail and when (:class:`FaultSpec`), and how
the bag is laid out (:class:`TopicRates`, :class:`TopicNames`). Guidance, physics and
fault injection live elsewhere in :mod:`rudder_fd.sim` and only read these records.

Scenarios come from YAML files whose schema is these dataclasses nested, with the unit in
every key name::

    name: my_survey
    description: one line shown by 'rudder-fd simulate --list'
    vehicle: sailfish210
    duration_s: 900
    mission: {kind: lawnmower, speed_mps: 2.0, depth_m: 10, leg_length_m: 300}
    environment:
      current: {speed_mps: 0.1, direction_deg: 45}
      waves: {significant_height_m: 0.5, peak_period_s: 7}
    faults:
      - {fin: starboard, type: deflection, onset_s: 300, offset_deg: -15}

Every record validates itself when it is built, and :func:`scenario_from_dict` rejects
unknown keys, wrong types and non-finite numbers, so a typo never falls back to a default.
Each error is one :class:`~rudder_fd.errors.ScenarioError` line naming the source and the
field path. The library is the YAML files in ``rudder_fd/data/scenarios`` plus fault
scenarios generated from :data:`DEFAULT_SCENARIO` (see :func:`list_scenarios`).

Fault offsets follow the sign convention of :mod:`rudder_fd.fins` (the paper's section 2.2):
vertical fins + = trailing edge to starboard, horizontal fins + = trailing edge up.
"""
from __future__ import annotations

from rudder_fd.faults import FaultType
from rudder_fd.sim.scenario.fault_spec import parse_fault
from rudder_fd.sim.scenario.files import scenario_from_dict
from rudder_fd.sim.scenario.library import (DEFAULT_SCENARIO, GENERATED_DURATION_S, GENERATED_LOSS,
                                            GENERATED_OFFSET_DEG, GENERATED_ONSET_S, LIBRARY_FILES, SCENARIO_DIR,
                                            list_scenarios, load_scenario, scenario_names)
from rudder_fd.sim.scenario.records import (Current, Environment, FaultSpec, Mission, MissionKind, Scenario,
                                            Setpoint, TopicNames, TopicRates, Waves, ZigZag, check_topic_name)
from rudder_fd.sim.scenario.validation import (FAULT_SPEC_FORMAT, MAX_DEPTH_M, MAX_DISTANCE_M, MAX_DURATION_S,
                                               MAX_OFFSET_DEG, MAX_RATE_HZ, MAX_SPEED_MPS)

__all__ = ['DEFAULT_SCENARIO', 'FAULT_SPEC_FORMAT', 'GENERATED_DURATION_S', 'GENERATED_LOSS', 'GENERATED_OFFSET_DEG',
           'GENERATED_ONSET_S', 'LIBRARY_FILES', 'MAX_DEPTH_M', 'MAX_DISTANCE_M', 'MAX_DURATION_S', 'MAX_OFFSET_DEG',
           'MAX_RATE_HZ', 'MAX_SPEED_MPS', 'SCENARIO_DIR', 'Current', 'Environment', 'FaultSpec', 'FaultType',
           'Mission', 'MissionKind', 'Scenario', 'Setpoint', 'TopicNames', 'TopicRates', 'Waves', 'ZigZag',
           'check_topic_name', 'list_scenarios', 'load_scenario', 'parse_fault', 'scenario_from_dict',
           'scenario_names']
