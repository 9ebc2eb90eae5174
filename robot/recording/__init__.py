"""Recording, replay and reports: the robot's Zenoh traffic in MCAP files.

One MCAP channel per Zenoh key (the topic is the key, ``pneuma/<id>/arm/measured_js``), message
encoding ``json`` (the payload as it travelled), schema encoding ``jsonschema`` (the pydantic model's
JSON Schema, named ``pneuma.<message>/1``: see :mod:`.schema`). A message's log time is when the
recorder received it (ns since the epoch), its publish time the robot's ``stamp`` (ns of the robot's
clock) where it has one, and its MCAP sequence its ``seq``. The robot's
:class:`~pneuma.robot.protocol.RobotInfo` is stored twice: as a message on ``pneuma/<id>/info`` and in
the metadata record ``pneuma.robot_info``.

- :mod:`.writer`: :class:`~.writer.Recorder`, in process (``start(session, robot_id, path)``,
  ``stop() -> summary``) or as ``pneuma record``.
- :mod:`.reader`: :func:`~.reader.read_recording` (per topic, decoded; gaps from ``seq``).
- :mod:`.replay`: :class:`~.replay.Replay`, a recording played back on Zenoh as if it were the robot.
- :mod:`.report`: one self-contained HTML report of a recording (and of an experiment).
  It assembles the page from :mod:`.series` (the time series, paired by stamp), :mod:`.metrics`
  (every metric, beside the paper's), :mod:`.plots` (inline PNG) and :mod:`.html_page` (the HTML).
"""
