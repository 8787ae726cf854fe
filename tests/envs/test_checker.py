"""check_environment on the optional parts of the contract (observe, teachers, boxes, exceptions),
with the template environment of examples/lamp_room.py as the well-behaved case."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import saht
from saht.envs import check_environment
from saht.errors import EnvironmentFailure
from saht.plugins import import_user_modules

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "lamp_room.py"
import_user_modules([str(EXAMPLE)])
LampRoom = type(saht.make("lamp-room"))


def test_the_template_environment_passes():
    check_environment(LampRoom())
    check_environment(LampRoom(noise=0.01), seed=4)


class NoSound(LampRoom):
    def observe(self):
        return {"hand": self._hand.copy()}


class LyingTeacher(LampRoom):
    def policy_demonstrations(self, subspace, n, seed):
        return [
            (policy, outcome + 0.3) for policy, outcome in super().policy_demonstrations(subspace, n, seed)
        ]


class BadProcedure(LampRoom):
    def procedure_demonstrations(self, subspace, n, seed):
        return [((("door", np.zeros(2)), ("hand", np.zeros(2))), np.array([0.5]))] * n


class MissingTeacher(LampRoom):
    policy_demonstrations = None


class OutsideGoals(LampRoom):
    def test_goals(self):
        goals = super().test_goals()
        goals["lamp"] = goals["lamp"] + 2.0
        return goals


class OutsideOutcome(LampRoom):
    def execute(self, primitive):
        outcomes = super().execute(primitive)
        outcomes["hand"] = outcomes["hand"] * 3.0
        return outcomes


class Raising(LampRoom):
    def execute(self, primitive):
        raise ZeroDivisionError("the motor controller divided by zero")


@pytest.mark.parametrize(
    ("env_class", "message"),
    [
        (NoSound, "observe\\(\\) must give every outcome subspace; it lacks lamp"),
        (LyingTeacher, "policy demonstration for 'hand' claims .* but, replayed from reset, reaches"),
        (BadProcedure, "procedure for 'lamp' has a part 'door'"),
        (MissingTeacher, "names policy teachers but policy_demonstrations\\(\\) is missing"),
        (OutsideGoals, "test goals of 'lamp' lie outside the box of 'lamp'"),
        (OutsideOutcome, "outcomes of execute\\(\\) lie outside the box of 'hand'"),
        (Raising, "Raising.execute\\(\\) raised ZeroDivisionError: the motor controller divided by zero"),
    ],
)
def test_each_broken_part_is_named(env_class, message):
    with pytest.raises(EnvironmentFailure, match=message):
        check_environment(env_class())
