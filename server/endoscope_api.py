"""The endoscope's HTTP routes: ``GET``, ``PUT``, ``DELETE /api/robots/{id}/endoscope``.

Apart from server/app.py, which keeps every other route, to keep that file small; the routes answer
and document their errors as the others do (``{"detail": ...}``, ``ConsoleError``). No postponed
annotations here: FastAPI reads the routes' ``Who`` (built in the function) when they are declared.
"""

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Annotated, Any

from fastapi import Depends, FastAPI
from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.server.access.tokens import Identity
from pneuma.server.console import Console, NotFoundError
from pneuma.server.endoscope import Endoscope

if TYPE_CHECKING:
    from pneuma.server.viewer import Viewer


def add_endoscope_routes(
    app: FastAPI,
    console: Console,
    viewers: Mapping[str, "Viewer"],
    identify: Callable[..., Identity],
    read: dict[int | str, dict[str, Any]],
    write: dict[int | str, dict[str, Any]],
) -> None:
    """``GET``/``PUT``/``DELETE /api/robots/{id}/endoscope``; ``identify``: the API's bearer check."""
    Who = Annotated[Identity, Depends(identify)]

    def endoscope_of(robot_id: str) -> Endoscope:
        console.link(robot_id)
        viewer = viewers.get(robot_id)
        if viewer is None:
            raise NotFoundError(
                f"robot {robot_id} is known but its scene is not ready yet; retry in a moment"
            )
        return viewer.endoscope

    @app.get("/api/robots/{robot_id}/endoscope", response_model=P.EndoscopeState, responses=read)
    def endoscope(robot_id: str, _: Who) -> P.EndoscopeState:
        """The simulated endoscope's pose in ``base`` (the default beside the RCM until one is set)."""
        return endoscope_of(robot_id).state()

    @app.put("/api/robots/{robot_id}/endoscope", response_model=P.EndoscopeState, responses=write)
    def set_endoscope(robot_id: str, body: P.EndoscopePose, ident: Who) -> P.EndoscopeState:
        """Put the simulated endoscope at a position looking at a point (m, ``base``): an operator,
        the lease holder if someone holds it; 422 with the valid ranges. It moves no robot."""
        return endoscope_of(robot_id).set_pose(ident, body, "api")

    @app.delete("/api/robots/{robot_id}/endoscope", response_model=P.EndoscopeState, responses=write)
    def reset_endoscope(robot_id: str, ident: Who) -> P.EndoscopeState:
        """Back to the default pose beside the RCM (it follows the RCM)."""
        return endoscope_of(robot_id).reset(ident, "api")
