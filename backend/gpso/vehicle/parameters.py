"""The parameters that shape how a vehicle flies a mission, read from it before an upload, and
what they mean for the flown check of the safety certificate.

Per autopilot, the parameters and their units (the firmware's own):

- **ArduCopter** (AC_WPNav.cpp, ArduCopter/Parameters.cpp, AP_Terrain.cpp): WPNAV_SPEED (cm/s,
  the default horizontal speed), WPNAV_ACCEL (cm/s²), WPNAV_RADIUS (cm: a waypoint counts as
  reached inside it; the mission's own acceptance radius, NAV_WAYPOINT param2, is ignored by
  ArduCopter), WPNAV_SPEED_UP / WPNAV_SPEED_DN (cm/s), RTL_ALT (cm above home), TERRAIN_ENABLE.
  ArduCopter takes any DO_CHANGE_SPEED of at least 0.2 m/s (AC_WPNav ``set_speed_NE_cms``): no
  parameter caps a mission's speed.
- **PX4** (mc_pos_control, navigator params): MPC_XY_CRUISE (m/s), MPC_XY_VEL_MAX (m/s: faster
  mission speeds are clamped to it), MPC_ACC_HOR (m/s²), NAV_ACC_RAD (m: the acceptance radius
  used when an item gives none; a multicopter uses the item's param2), MPC_Z_V_AUTO_UP / _DN
  (m/s), RTL_RETURN_ALT (m above home). PX4 has no terrain following in missions.

PARAM_VALUE carries a float: ArduPilot casts every type to it
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST), PX4 puts an integer's bytes in it (…_BYTEWISE).
"""

from __future__ import annotations

import struct

from pydantic import BaseModel, Field
from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import Autopilot
from gpso.scenario import FlightModel

__all__ = ["NAMES", "VehicleLimits", "decode", "limits_of"]

#: The parameters read from each autopilot, with the factor that makes each SI.
_SCALE: dict[Autopilot, dict[str, float]] = {
    "ardupilot": {
        "WPNAV_SPEED": 0.01,
        "WPNAV_ACCEL": 0.01,
        "WPNAV_RADIUS": 0.01,
        "WPNAV_SPEED_UP": 0.01,
        "WPNAV_SPEED_DN": 0.01,
        "RTL_ALT": 0.01,
        "TERRAIN_ENABLE": 1.0,
    },
    "px4": {
        "MPC_XY_CRUISE": 1.0,
        "MPC_XY_VEL_MAX": 1.0,
        "MPC_ACC_HOR": 1.0,
        "NAV_ACC_RAD": 1.0,
        "MPC_Z_V_AUTO_UP": 1.0,
        "MPC_Z_V_AUTO_DN": 1.0,
        "RTL_RETURN_ALT": 1.0,
    },
}
#: Which parameter means what, per autopilot.
_MEANING: dict[Autopilot, dict[str, str]] = {
    "ardupilot": {
        "cruise_mps": "WPNAV_SPEED",
        "acceleration_mps2": "WPNAV_ACCEL",
        "waypoint_radius_m": "WPNAV_RADIUS",
        "climb_mps": "WPNAV_SPEED_UP",
        "descent_mps": "WPNAV_SPEED_DN",
        "rtl_altitude_m": "RTL_ALT",
    },
    "px4": {
        "cruise_mps": "MPC_XY_CRUISE",
        "max_speed_mps": "MPC_XY_VEL_MAX",
        "acceleration_mps2": "MPC_ACC_HOR",
        "waypoint_radius_m": "NAV_ACC_RAD",
        "climb_mps": "MPC_Z_V_AUTO_UP",
        "descent_mps": "MPC_Z_V_AUTO_DN",
        "rtl_altitude_m": "RTL_RETURN_ALT",
    },
}
#: The parameter names each autopilot is asked for.
NAMES: dict[Autopilot, tuple[str, ...]] = {a: tuple(t) for a, t in _SCALE.items()}
_INTEGER = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B",
    mavlink.MAV_PARAM_TYPE_INT8: "<b",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H",
    mavlink.MAV_PARAM_TYPE_INT16: "<h",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I",
    mavlink.MAV_PARAM_TYPE_INT32: "<i",
}


def decode(value: float, kind: int, bytewise: bool) -> float:
    """A PARAM_VALUE's number: an integer's bytes taken back out of the float when the
    vehicle encodes bytewise, else the float as it is."""
    fmt = _INTEGER.get(kind)
    if not bytewise or fmt is None:
        return float(value)
    raw = struct.pack("<f", value)[: struct.calcsize(fmt)]
    return float(struct.unpack(fmt, raw)[0])


class VehicleLimits(BaseModel):
    """How the vehicle will fly its mission, from its parameters (SI units); None where it did
    not say."""

    autopilot: Autopilot
    parameters: dict[str, float] = Field(description="Every parameter read, as the vehicle has it.")
    cruise_mps: float | None = None
    max_speed_mps: float | None = Field(
        None, description="The fastest a mission may ask (PX4's MPC_XY_VEL_MAX; ArduCopter: none)."
    )
    acceleration_mps2: float | None = None
    waypoint_radius_m: float | None = Field(
        None,
        description="Where it counts a waypoint reached: ArduCopter's WPNAV_RADIUS; PX4 uses the "
        "mission's own radius (NAV_ACC_RAD only where an item gives none).",
    )
    climb_mps: float | None = None
    descent_mps: float | None = None
    rtl_altitude_m: float | None = Field(None, description="Return-to-launch altitude above home.")
    terrain_following: bool | None = None
    missing: list[str] = Field(default_factory=list, description="Parameters that did not come.")

    def flight_model(self, mission_radius_m: float, assumed: FlightModel) -> FlightModel:
        """The flight model of the certificate's flown check for this vehicle: its own
        acceleration, vertical limits and waypoint radius, where it gave them (``assumed``'s
        elsewhere); a PX4 counts a waypoint reached inside the mission's own radius."""
        radius = mission_radius_m if self.autopilot == "px4" else self.waypoint_radius_m
        return FlightModel(
            acceleration_mps2=self.acceleration_mps2 or assumed.acceleration_mps2,
            waypoint_radius_m=radius or assumed.waypoint_radius_m,
            climb_mps=self.climb_mps or assumed.climb_mps,
            descent_mps=self.descent_mps or assumed.descent_mps,
        )


def limits_of(
    autopilot: Autopilot, read: dict[str, float], terrain_capability: bool
) -> VehicleLimits:
    """The limits the parameters ``read`` (decoded, the vehicle's units) give."""
    scale = _SCALE[autopilot]
    si = {name: read[name] * scale[name] for name in read if name in scale}
    fields: dict[str, float | None] = {
        meaning: si.get(name) for meaning, name in _MEANING[autopilot].items()
    }
    terrain: bool | None = False
    if autopilot == "ardupilot":
        enabled = read.get("TERRAIN_ENABLE")
        terrain = None if enabled is None else bool(enabled) and terrain_capability
    return VehicleLimits(
        autopilot=autopilot,
        parameters=dict(read),
        terrain_following=terrain,
        missing=[n for n in NAMES[autopilot] if n not in read],
        **fields,
    )
