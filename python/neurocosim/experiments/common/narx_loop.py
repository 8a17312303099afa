"""The loop of an inverse NARX controller FMU around its plant, as SSP elements (the motor's R1–R5
and the chemostat's tests are both this loop):

    reference (Schedule1x256) ──▶ controller.<ref>
    <disturbance> (Schedule, channel 1) ──▶ plant.<disturbance input>
    controller.<u> ──▶ plant ──▶ sensor (Instruments, channel 1) ──▶ controller.<y>

The controller's signal names are the plant's (NarxController.u is a plant input, .y a plant
output)."""
from __future__ import annotations

from typing import Dict, List, Tuple

from ...fmubuild.narx_fmu import NarxController
from ...ssp.model import Component, Connection
from .ssp_files import SCHEDULE_VARIANT
from .ssp_files import _component


def narx_loop(c: NarxController, plant: Tuple[str, str, Dict[str, float]], disturbance: Tuple[str, str, Dict[str, float]],
              sensor: Tuple[str, Dict[str, float]], reference: Dict[str, float],
              controller: Dict[str, float]) -> Tuple[List[Component], List[Connection]]:
    """Components and connections. plant = (element name, FMU, start values), disturbance =
    (element name, plant input it drives, Schedule start values), sensor = (element name,
    Instruments start values); reference and controller: start values."""
    plant_name, plant_fmu, plant_values = plant
    dist_name, dist_input, dist_values = disturbance
    sensor_name, sensor_values = sensor
    components = [
        _component("reference", SCHEDULE_VARIANT, reference, {"y[1]": "output"}),
        _component(dist_name, "Schedule", dist_values, {"y[1]": "output"}),
        _component("controller", c.identifier, controller, {c.ref: "input", c.y: "input", c.u: "output"}),
        _component(plant_name, plant_fmu, plant_values, {c.u: "input", dist_input: "input", c.y: "output"}),
        _component(sensor_name, "Instruments", sensor_values, {"u[1]": "input", "y[1]": "output"}),
    ]
    connections = [Connection("reference", "y[1]", "controller", c.ref),
                   Connection(dist_name, "y[1]", plant_name, dist_input),
                   Connection("controller", c.u, plant_name, c.u),
                   Connection(plant_name, c.y, sensor_name, "u[1]"),
                   Connection(sensor_name, "y[1]", "controller", c.y)]
    return components, connections
