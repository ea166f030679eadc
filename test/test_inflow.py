"""The front end's inflow angle at the fins: sway and heave by their slow part (waves), rotation whole."""
import math

import numpy as np

from rudder_fd.chain.features import FLOW_TIME_S, FeatureFrontEnd
from rudder_fd.fins import FINS
from rudder_fd.vehicle import load_vehicle

RATE = 10.0


def test_the_inflow_keeps_the_trim_angle_and_drops_most_of_a_wave_swing():
    vehicle = load_vehicle('sailfish210')
    front = FeatureFrontEnd(RATE, vehicle.sensors, denoise=False, fin_geometry=vehicle.fins.geometry())
    u, trim_w, swing_w, period = 2.0, 0.07, 0.3, 8.0      # heave over ground in waves: 8.6 deg swing
    out = []
    for k in range(int(120 * RATE)):
        w = trim_w + swing_w * math.sin(2 * math.pi * k / RATE / period)
        out.append(front._flow(u, 0.0, w, 0.0, 0.0, 0.0))
    late = np.degrees(np.array(out[int(60 * RATE):]))
    port = FINS.index('port')
    trim = abs(math.degrees(math.atan2(trim_w, u)))
    swing = math.degrees(math.atan2(swing_w, u))
    # the elevators see the heave; the mean stays the trim angle of attack
    assert abs(abs(float(np.mean(late[:, port]))) - trim) < 0.1
    # a first-order mean over FLOW_TIME_S passes 1 / sqrt(1 + (w tau)^2) of the swing
    gain = 1.0 / math.sqrt(1.0 + (2 * math.pi / period * FLOW_TIME_S) ** 2)
    amplitude = (float(np.max(late[:, port])) - float(np.min(late[:, port]))) / 2
    assert abs(amplitude - gain * swing) < 0.15 * gain * swing
    # the rudders see no heave
    assert np.allclose(late[:, FINS.index('top')], 0.0, atol=1e-9)
    # a yaw rate loads the rudders at once: the rotation's inflow is not averaged
    turn = front._flow(u, 0.0, trim_w, 0.0, 0.0, 0.3)
    x_top = vehicle.fins.geometry()[0][FINS.index('top')][0]
    assert abs(abs(math.degrees(turn[FINS.index('top')])) - abs(math.degrees(math.atan2(0.3 * x_top, u)))) < 0.01
