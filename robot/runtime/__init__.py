"""The robot runtime: operating states and modes, limits and watchdogs, the paced loop.
Nothing here knows Zenoh; the node (``pneuma.robot.node``) puts it on the network."""
