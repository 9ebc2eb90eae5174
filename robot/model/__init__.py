"""The robot's model: parameters, kinematics and static force maps.

Pure numpy/scipy: nothing here imports Zenoh, viser or FastAPI, so the plant (``pneuma.sim``), the
controllers and the tools can all share it.
"""
