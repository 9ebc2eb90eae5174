"""The robot's Zenoh node: the only robot-side code that knows key names (from the protocol)."""
