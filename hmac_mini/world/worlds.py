"""The book's named worlds: which latent effects a flight meets (issue 10; chapters 2, 5, 7).

A world fixes the latent side of every scenario: the air plate the vehicle carries and the
distributions of the latent processes (:class:`hmac_mini.world.latent.LatentParams`). The
fans' wind, the vehicle and the sensors are the same in every world. The wind condition is
chosen per flight (:meth:`World.scenario`).

* ``benign``: the book's original world, bit for bit (the default). Its latent force is a
  slowly drifting, mostly vertical thrust error whose shape lies in the manageable
  features' span: the hierarchy has little to win there.
* further worlds add latent effects whose shape changes along the path and lies outside
  that span (see :data:`WORLDS`; each number's source sits with its physics in
  :mod:`hmac_mini.world.latent`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hmac_mini.world.environment import Scenario
from hmac_mini.world.latent import LatentParams
from hmac_mini.world.wind import WindCondition


@dataclass(frozen=True)
class World:
    """One named world.

    Attributes:
        name: the world's name (``--world NAME``).
        summary: one line for listings and results files.
        training_plate, test_plate, transfer_plate: the air plates of the training flights,
            the test flights and the transfer test (names in
            :data:`hmac_mini.world.latent.AIR_PLATES`).
        latent: the latent processes' distributions.
    """

    name: str
    summary: str
    training_plate: str = "type1"
    test_plate: str = "type1"
    transfer_plate: str = "type2"
    latent: LatentParams = field(default_factory=LatentParams)

    def scenario(self, condition: str | WindCondition, plate: str | None = None) -> Scenario:
        """The simulator's :class:`Scenario` for one wind condition in this world."""
        return Scenario(condition, self.test_plate if plate is None else plate, self.latent)


WORLDS: dict[str, World] = {
    w.name: w for w in (
        World("benign", "the book's original world: thrust error, draft and a level plate; "
                        "latent shapes inside the manageable span"),
    )
}
DEFAULT_WORLD = "benign"


def world(name: str) -> World:
    """Look a world up by name, with an error that lists the valid names."""
    try:
        return WORLDS[name]
    except KeyError:
        raise ValueError(f"unknown world {name!r}; valid: {', '.join(WORLDS)}") from None
