"""The console's commands: pneuma server, pneuma up, pneuma token."""
