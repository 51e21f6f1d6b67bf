"""Tiny agents that misbehave on purpose, for the runner's fault-isolation tests.

Loaded by path (``tests/harness/runner/fault_agents.py:Name``), as a user agent would be.
"""

from __future__ import annotations

import math
import os
import time

from agents.api import AutonomousAgent, Track, VehicleControl


class Straight(AutonomousAgent):
    """Holds the wheel straight at a gentle throttle; no sensors."""

    def run_step(self, input_data, timestamp):
        return VehicleControl(throttle=0.4)


class Standstill(AutonomousAgent):
    """Brakes forever (the route ends on its timeout or blocked criterion)."""

    def run_step(self, input_data, timestamp):
        return VehicleControl(brake=1.0)


class RaiseInSetup(AutonomousAgent):
    def setup(self, path_to_conf_file):
        raise RuntimeError("cannot load weights from nowhere")

    def run_step(self, input_data, timestamp):
        return VehicleControl()


class RaiseInRunStep(AutonomousAgent):
    """Drives for 1 s of simulation time, then raises."""

    def run_step(self, input_data, timestamp):
        if timestamp >= 1.0:
            raise ValueError("planner exploded")
        return VehicleControl(throttle=0.4)


class HangInRunStep(AutonomousAgent):
    """Blocks (in Python) from t = 0.5 s on."""

    def run_step(self, input_data, timestamp):
        if timestamp >= 0.5:
            time.sleep(3600)
        return VehicleControl(throttle=0.4)


class NaNControl(AutonomousAgent):
    def run_step(self, input_data, timestamp):
        return VehicleControl(throttle=0.3, steer=math.nan if timestamp >= 0.5 else 0.0)


class OutOfRange(AutonomousAgent):
    def run_step(self, input_data, timestamp):
        return VehicleControl(throttle=1.5)


class NotAControl(AutonomousAgent):
    def run_step(self, input_data, timestamp):
        return (0.5, 0.0, 0.0)


class BadSensors(AutonomousAgent):
    def sensors(self):
        return [{"type": "sensor.camera.xray", "id": "x"}]

    def run_step(self, input_data, timestamp):
        return VehicleControl()


class KillWorker(AutonomousAgent):
    """Takes its whole process down, as a segfault would."""

    def run_step(self, input_data, timestamp):
        os._exit(9)


class KillWorkerWhileFlagged(AutonomousAgent):
    """Takes its process down while ``IB_TEST_KILL_WORKER=1``, else drives as ``Straight``
    (a harness failure that a rerun mends)."""

    def run_step(self, input_data, timestamp):
        if os.environ.get("IB_TEST_KILL_WORKER") == "1":
            os._exit(9)
        return VehicleControl(throttle=0.4)


class SpeedReader(AutonomousAgent):
    """Declares a speedometer and GNSS; drives straight; checks what it gets."""

    def setup(self, path_to_conf_file):
        self.track = Track.SENSORS
        self.seen: list[str] = []

    def sensors(self):
        return [{"type": "sensor.speedometer", "id": "speed"},
                {"type": "sensor.other.gnss", "id": "gps", "x": 0.0, "y": 0.0, "z": 0.0,
                 "roll": 0.0, "pitch": 0.0, "yaw": 0.0}]

    def run_step(self, input_data, timestamp):
        assert set(input_data) == {"speed", "gps"}, sorted(input_data)
        assert self._global_plan and self._global_plan_world_coord
        return VehicleControl(throttle=0.4)


class SlowStraight(Straight):
    """Straight, but each step takes 5 ms of wall time (to be killed mid-suite)."""

    def run_step(self, input_data, timestamp):
        time.sleep(0.005)
        return super().run_step(input_data, timestamp)


class ConstantVelocityPredictor(Straight):
    """Privileged; publishes a constant-velocity forecast (0.5 .. 2 s) of every vehicle."""

    def setup(self, path_to_conf_file):
        self.track = Track.PRIVILEGED
        self.published = 0

    def run_step(self, input_data, timestamp):
        import numpy as np

        view = input_data["privileged"][1]
        o = view.objects
        horizon = np.array([0.5, 1.0, 1.5, 2.0])
        self.predictions = {
            int(o.ids[i]): (timestamp + horizon,
                            np.stack([o.x[i] + o.vx[i] * horizon, o.y[i] + o.vy[i] * horizon], 1))
            for i in range(len(o.ids))
            if o.cls[i] == 0 and math.hypot(o.x[i] - view.ego.x, o.y[i] - view.ego.y) < 40.0}
        self.published += len(self.predictions)
        return super().run_step(input_data, timestamp)
