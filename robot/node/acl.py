"""The router's access control: Zenoh's ``access_control`` section, subjects by certificate common name.

Default deny. Every rule below is checked by the router on the link of the certificate's holder;
``ingress`` is what that holder sends into the router, ``egress`` what the router passes on to it.
What reaches anyone has first passed the sender's ingress rules, so egress is open on ``pneuma/**``
to every known certificate: the ingress rules are the gate.

- ``robot-<id>``: sends anything under its own ``pneuma/<id>/**`` (state, events, its liveliness,
  its queryables and their replies, its IO board's raw keys); nothing under another robot's keys.
- ``console`` and ``script-<name>``: commands (queries on ``cmd/**``), the pivot stream (puts on
  ``pivot/servo_jp``), a replay's control, ``info``; their commander liveliness token; subscriptions.
- ``monitor`` (monitors, recorders): subscriptions, liveliness subscriptions and queries, and the
  ``info`` query (read-only); no put, no command, no liveliness token.

This is a layer under the robot's own commander check (an HMAC over every command and setpoint,
``robot/node/auth.py``), not in place of it: a console certificate still needs the robot's credential.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from pneuma.robot.protocol import keys as K  # noqa: N812
from pneuma.robot.protocol.replay import REPLAY_CONTROL

ALL_MESSAGES = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
]
"""Every message kind Zenoh's access control filters (DEFAULT_CONFIG.json5, ``access_control``)."""
READ_MESSAGES = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]
ANY = f"{K.PREFIX}/**"


def _rule(rid: str, flows: list[str], messages: list[str], keys: list[str]) -> dict[str, Any]:
    return {"id": rid, "permission": "allow", "flows": flows, "messages": messages, "key_exprs": keys}


def access_control(robot_ids: Iterable[str], commanders: Iterable[str], monitors: Iterable[str]) -> dict:
    """The ``access_control`` section for these robots (each with certificate ``robot-<id>``), the
    commanding certificates (``console``, ``script-<name>``) and the read-only ones (``monitor``)."""
    robot_ids, commanders, monitors = sorted(set(robot_ids)), sorted(set(commanders)), sorted(set(monitors))
    rules = [
        _rule("egress_all", ["egress"], ALL_MESSAGES, [ANY]),
        _rule("read", ["ingress"], READ_MESSAGES, [ANY]),
        _rule("info", ["ingress"], ["query"], [f"{K.PREFIX}/*/{K.INFO}"]),
        _rule(
            "command",
            ["ingress"],
            ["query"],
            [f"{K.PREFIX}/*/{K.CMD}/**", f"{K.PREFIX}/*/{REPLAY_CONTROL}"],
        ),
        _rule("stream", ["ingress"], ["put"], [f"{K.PREFIX}/*/{K.PIVOT_SERVO_JP}"]),
        _rule("commander_token", ["ingress"], ["liveliness_token"], [f"{K.PREFIX}/*/{K.COMMANDERS}/*"]),
    ]
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    everyone: list[str] = []
    for rid in robot_ids:
        rules.append(_rule(f"own_{rid}", ["ingress"], ALL_MESSAGES, [f"{K.PREFIX}/{rid}/**"]))
        subjects.append({"id": f"robot_{rid}", "cert_common_names": [f"robot-{rid}"]})
        policies.append({"id": f"robot_{rid}", "rules": [f"own_{rid}"], "subjects": [f"robot_{rid}"]})
        everyone.append(f"robot_{rid}")
    if commanders:
        subjects.append({"id": "commanders", "cert_common_names": commanders})
        rules_c = ["read", "info", "command", "stream", "commander_token"]
        policies.append({"id": "commanders", "rules": rules_c, "subjects": ["commanders"]})
        everyone.append("commanders")
    if monitors:
        subjects.append({"id": "monitors", "cert_common_names": monitors})
        policies.append({"id": "monitors", "rules": ["read", "info"], "subjects": ["monitors"]})
        everyone.append("monitors")
    if everyone:
        policies.append({"id": "egress", "rules": ["egress_all"], "subjects": everyone})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def for_roles(roles: Iterable[str]) -> dict:
    """The section for every role with a certificate (``robot/node/certs.py``'s role names)."""
    from pneuma.robot.node.certs import ROBOT_PREFIX, SCRIPT_PREFIX

    roles = list(roles)
    robots = [r[len(ROBOT_PREFIX) :] for r in roles if r.startswith(ROBOT_PREFIX)]
    commanders = [r for r in roles if r == "console" or r.startswith(SCRIPT_PREFIX)]
    monitors = [r for r in roles if r == "monitor"]
    return access_control(robots, commanders, monitors)
