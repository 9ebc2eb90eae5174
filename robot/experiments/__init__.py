"""The seeds' experiments, reproduced in simulation: plant and controllers in lockstep, in process,
with sensor noise and plant-model mismatch on by default. ``pneuma experiment --list`` names them."""
