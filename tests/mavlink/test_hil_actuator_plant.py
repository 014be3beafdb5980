"""The HIL server's actuator seam: a plant that takes actuator positions (interfaces.ActuatorPlant) is handed
them through hold_actuators, and handed back to u (None) on force/torque commands; other plants get u only."""

from __future__ import annotations

import io
import socket

import numpy as np
import pytest

from taxitest.interfaces import ActuatorPlant, Actuators
from taxitest.mavlink.channels import IDLE_FULL_BRAKES, ChannelMap
from taxitest.mavlink.hil_server import HilServer
from taxitest.mavlink.peers import open_peer_link
from taxitest.plants.unicycle import UnicyclePlant

from mavlink_helpers import (
    HIL_DT,
    HIL_MODEL,
    HIL_START,
    KLAF_ELEVATION,
    ScriptedClient,
    controls,
    free_port,
    in_thread,
    klaf_run,
)

STEP_USEC = round(HIL_DT * 1e6)
NAN = float("nan")


class PositionsPlant(UnicyclePlant):
    """A unicycle that also takes actuator positions: it records what it was told to hold before each step."""

    def __init__(self):
        super().__init__(HIL_MODEL, dt=HIL_DT)
        self.positions: Actuators | None = None
        self.held: list[Actuators | None] = []

    def hold_actuators(self, positions: Actuators | None) -> None:
        self.positions = positions

    def step(self, u):
        self.held.append(self.positions)
        return super().step(u)


def serve(plant, mode: str, script) -> list:
    port = free_port(socket.SOCK_STREAM)
    peer_link = open_peer_link(f"tcpin:127.0.0.1:{port}", 1, 1)
    server = HilServer(plant, peer_link, frame=klaf_run().frame, elevation_m=KLAF_ELEVATION, start=HIL_START,
                       channels=ChannelMap(HIL_MODEL, HIL_DT, mode), duration=len(script) * HIL_DT, lockstep=True,
                       timeout=5.0, wait_first=10.0, say=io.StringIO())
    thread, box = in_thread(server)
    client = ScriptedClient(f"tcp:127.0.0.1:{port}", STEP_USEC)
    client.run(lambda k, _: controls(*script[min(k, len(script) - 1)]))
    thread.join(10)
    client.close()
    peer_link.close()
    assert box["result"].status == "finished", box
    return box["result"].records


def test_a_plant_that_takes_positions_is_handed_them_and_the_failsafe():
    plant = PositionsPlant()
    assert isinstance(plant, ActuatorPlant)
    # values exact in float32 (the channels' type)
    script = [(0.5, 0.0, 0.25, -0.375), (1.0, 0.0, 0.0, 0.0), (1.0, NAN, 0.0, 0.0), (0.25, 1.0, 1.0, 1.0)]
    records = serve(plant, "actuators", script)
    expected = [Actuators(*script[0]), Actuators(*script[1]), IDLE_FULL_BRAKES, Actuators(*script[3])]
    assert plant.held == expected  # a NaN brake never reaches the plant: it holds idle and full brakes
    assert [r.actuators for r in records] == expected


def test_force_torque_commands_hand_the_plant_back_to_u():
    plant = PositionsPlant()
    plant.positions = Actuators(1.0, 0.0, 0.0, 0.0)  # left over from an earlier actuator command
    records = serve(plant, "force_torque", [(0.5, 0.1), (1.0, -1.0)])
    assert plant.held == [None, None]
    np.testing.assert_allclose(records[1].u, [HIL_MODEL.force_max, HIL_MODEL.torque_min])


def test_a_force_torque_plant_gets_the_positions_as_u():
    plant = UnicyclePlant(HIL_MODEL, dt=HIL_DT)
    assert not isinstance(plant, ActuatorPlant)
    records = serve(plant, "actuators", [(1.0, 0.0, 0.0, 0.0)] * 2)
    assert records[-1].u[0] == pytest.approx(HIL_MODEL.force_max)  # full throttle = force_max (channels.py)
