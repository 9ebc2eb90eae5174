"""The ``device`` IO backend: an external IO board over the raw-IO protocol on Zenoh
(:mod:`pneuma.robot.rawio`). The robot sends DAC counts each tick and reads the newest frame the
board sent; the counts' calibration to SI is here, on the robot side."""

from __future__ import annotations

import threading

import zenoh
from pneuma.robot import protocol
from pneuma.robot.io.signals import F64, SensorFrame
from pneuma.robot.rawio import Calibration, RawSensors, RawValves, sensors_key, valves_key, volts_to_dac


class DeviceIO:
    """Implements :class:`pneuma.robot.io.base.RobotIO`; it has no simulation controls."""

    kind = "device"

    def __init__(self, session: zenoh.Session, robot_id: str, calibration: Calibration | None = None) -> None:
        self.cal = calibration or Calibration.nominal()
        self._lock = threading.Lock()
        self._raw: RawSensors | None = None
        self.malformed = 0
        self._seq = 0
        enc = zenoh.Encoding("application/json").with_schema(protocol.encoding_name("io.valves"))
        self._pub = session.declare_publisher(
            valves_key(robot_id), encoding=enc, congestion_control=zenoh.CongestionControl.DROP
        )
        self._sub = session.declare_subscriber(sensors_key(robot_id), self._on_sensors)

    def _on_sensors(self, sample: zenoh.Sample) -> None:
        try:
            raw = protocol.decode(RawSensors, sample.payload.to_bytes())
        except protocol.ProtocolError:
            self.malformed += 1
            return
        with self._lock:
            if self._raw is None or raw.seq > self._raw.seq:
                self._raw = raw

    def exchange(self, volts: F64, vent: bool) -> SensorFrame | None:
        msg = RawValves(seq=self._seq, dac=volts_to_dac(volts), vent=vent)
        self._seq += 1
        self._pub.put(msg.to_json())
        with self._lock:
            raw = self._raw
        return None if raw is None else self.cal.to_frame(raw, 0.0)

    def close(self) -> None:
        self._sub.undeclare()
        self._pub.undeclare()
