"""Guidance: a scenario's mission -> depth, heading and speed references over time.

Lawnmower and waypoint missions use line-of-sight (LOS) path following along the legs
(Fossen 2011, section 10.3): ``psi_d = path angle + atan(-e / Delta)`` with cross-track
error ``e`` and look-ahead ``Delta``; a leg ends when the vehicle is within the acceptance
radius of its end. When the legs run out the pattern is flown back the other way.
Schedule missions hold each setpoint until the next. A zigzag adds a square wave to the
heading reference.
"""
from __future__ import annotations

import math

from rudder_fd.sim.autopilot import Reference, wrap_angle
from rudder_fd.sim.scenario import Mission, MissionKind


def lawnmower_waypoints(m: Mission) -> list[tuple[float, float]]:
    """Corner points (north, east) of a lawnmower pattern starting at the origin (m)."""
    h = math.radians(m.heading_deg)
    along = (math.cos(h), math.sin(h))
    side = (-math.sin(h), math.cos(h))          # to starboard of the first leg
    pts = [(0.0, 0.0)]
    for leg in range(m.legs):
        lane = leg * m.spacing_m
        far = m.leg_length_m if leg % 2 == 0 else 0.0
        near = m.leg_length_m - far
        if leg > 0:
            pts.append((near * along[0] + lane * side[0], near * along[1] + lane * side[1]))
        pts.append((far * along[0] + lane * side[0], far * along[1] + lane * side[1]))
    return pts


class Guidance:
    """Stateful reference generator; call :meth:`reference` with increasing time."""

    def __init__(self, mission: Mission, lookahead_m: float) -> None:
        self.mission = mission
        self.lookahead = lookahead_m
        if mission.kind is MissionKind.LAWNMOWER:
            self._points = [(n, e, mission.depth_m) for n, e in lawnmower_waypoints(mission)]
        elif mission.kind is MissionKind.WAYPOINTS:
            self._points = [(0.0, 0.0, mission.depth_m), *mission.waypoints]
        else:
            self._points = []
        self._leg = 1
        self._step = 1
        self._depth = mission.depth_m
        self._heading = math.radians(mission.heading_deg)
        self._speed = mission.speed_mps
        self._next_setpoint = 0

    def reference(self, t: float, north: float, east: float) -> Reference:
        """References at time ``t`` (s) for a vehicle at ``(north, east)`` (m)."""
        m = self.mission
        if m.kind is MissionKind.SCHEDULE:
            while self._next_setpoint < len(m.schedule) and m.schedule[self._next_setpoint].t_s <= t:
                sp = m.schedule[self._next_setpoint]
                if sp.depth_m is not None:
                    self._depth = sp.depth_m
                if sp.heading_deg is not None:
                    self._heading = math.radians(sp.heading_deg)
                if sp.speed_mps is not None:
                    self._speed = sp.speed_mps
                self._next_setpoint += 1
            heading = self._heading
        elif len(self._points) < 2:
            heading = self._heading
        else:
            heading = self._los(north, east)
        if m.zigzag is not None:
            phase = (t % m.zigzag.period_s) / m.zigzag.period_s
            heading += math.radians(m.zigzag.amplitude_deg) * (1.0 if phase < 0.5 else -1.0)
        return Reference(self._depth, wrap_angle(heading), self._speed)

    def _los(self, north: float, east: float) -> float:
        for _ in range(2 * len(self._points)):
            n0, e0, _ = self._points[self._leg - self._step]
            n1, e1, d1 = self._points[self._leg]
            dn, de = n1 - n0, e1 - e0
            length = math.hypot(dn, de)
            reached = math.hypot(n1 - north, e1 - east) < self.mission.acceptance_radius_m
            # past the leg end (along-track) counts as reached too
            if length > 1e-9 and not reached and (n1 - north) * dn + (e1 - east) * de >= 0.0:
                path = math.atan2(de, dn)
                cross = -(north - n0) * math.sin(path) + (east - e0) * math.cos(path)
                self._depth = d1
                self._heading = path
                return path + math.atan2(-cross, self.lookahead)
            self._advance_leg()
        return self._heading          # every point within the acceptance radius: hold heading

    def _advance_leg(self) -> None:
        nxt = self._leg + self._step
        if not 0 <= nxt < len(self._points):
            self._step = -self._step
            nxt = self._leg + self._step
        self._leg = nxt
