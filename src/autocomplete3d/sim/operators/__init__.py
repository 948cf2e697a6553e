"""A second family of simulated operators, and approaches to the orbit for every family.

The project's recogniser and fits were built on its own simulated pilots
(:mod:`autocomplete3d.sim.pilots`). The operators here are designed independently of them,
from the literature on human manual control (:mod:`.human`) and from the documented
behaviour of autopilot orbit modes (:mod:`.autopilot`), to measure how the project does on
flights it was not built on. Every family, the project's pilots included (:mod:`.project`),
can fly an approach first (:mod:`.approach`: take-off, hover, straight or curved transit, out
from the object's foot); :func:`fly_operator` flies and logs it (:mod:`.stick`: transmitter and
logger), and the flight carries its truth, ``orbit_start_index`` among it.
"""

from autocomplete3d.sim.operators.approach import (
    APPROACH_KINDS,
    Approach,
    ApproachKind,
    Mission,
    no_approach,
    random_approach,
)
from autocomplete3d.sim.operators.autopilot import (
    AutopilotOperator,
    AutopilotParams,
    AutopilotStyle,
)
from autocomplete3d.sim.operators.human import HumanOperator, HumanParams, Strategy
from autocomplete3d.sim.operators.project import ProjectOperator
from autocomplete3d.sim.operators.runner import (
    Family,
    OperatorFlight,
    family_of,
    fly_operator,
    make_operator,
    operator_from_dict,
    operator_to_dict,
    orbit_angle_from,
    random_operator,
)
from autocomplete3d.sim.operators.stick import LogParams, StickParams

__all__ = [
    "APPROACH_KINDS", "Approach", "ApproachKind", "Mission", "no_approach", "random_approach",
    "AutopilotOperator", "AutopilotParams", "AutopilotStyle",
    "HumanOperator", "HumanParams", "Strategy", "ProjectOperator",
    "Family", "OperatorFlight", "family_of", "fly_operator", "make_operator",
    "operator_from_dict", "operator_to_dict", "orbit_angle_from", "random_operator",
    "LogParams", "StickParams",
]
