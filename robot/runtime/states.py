"""CRTK operating states and their checked transitions."""

from __future__ import annotations

from pneuma.robot.protocol import State

# command -> {from state: to state}
TRANSITIONS: dict[str, dict[State, State]] = {
    "enable": {State.DISABLED: State.ENABLED, State.FAULT: State.ENABLED, State.ENABLED: State.ENABLED},
    "disable": {
        State.ENABLED: State.DISABLED,
        State.PAUSED: State.DISABLED,
        State.FAULT: State.DISABLED,
        State.DISABLED: State.DISABLED,
    },
    "pause": {State.ENABLED: State.PAUSED, State.PAUSED: State.PAUSED},
    "resume": {State.PAUSED: State.ENABLED, State.ENABLED: State.ENABLED},
}


def transition(command: str, state: State) -> State | str:
    """The state ``command`` leads to from ``state``, or why it is refused (a plain ``str``; note
    that a :class:`State` is a ``str`` too: test for ``State``)."""
    table = TRANSITIONS[command]
    if state in table:
        return table[state]
    allowed = ", ".join(s.value for s in table)
    return f"{command} is not allowed in {state.value}; it is allowed from {allowed}"
