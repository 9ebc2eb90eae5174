"""The console: bridges robots on Zenoh to a viser scene and an HTTP API, behind access control."""
