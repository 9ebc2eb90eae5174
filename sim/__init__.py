"""The pneumatic plant simulator: valve commands in, sensor readings out, as the hardware does.

It uses the robot model (:mod:`pneuma.robot.model`) and never imports the controllers.
"""
