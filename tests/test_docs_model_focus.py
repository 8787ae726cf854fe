"""docs/make_model_focus.py compares each model's share of episodes while new and later."""

import importlib.util
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("make_model_focus", ROOT / "docs" / "make_model_focus.py")
focus = sys.modules["make_model_focus"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(focus)


def test_a_model_chosen_mostly_while_new_has_the_higher_new_share():
    # model 0 from episode 0, model 1 from 10: chosen in 8 of its first 10 episodes, 2 of 20 later
    choice = np.array([-1] * 5 + [0] * 5 + [1] * 8 + [0] * 2 + [1] * 2 + [0] * 18)
    assert focus.shares(choice, [5, 10], window=10) == [(0.8, 0.1)]


def test_the_first_model_and_models_too_close_to_the_end_are_left_out():
    choice = np.zeros(30, dtype=int)
    assert focus.shares(choice, [0, 5, 15], window=10) == [(0.0, 0.0)]
    assert focus._row("r", []) == "| r | 0 | – | – | – |"
    assert focus._row("r", [(0.5, 0.25), (0.1, 0.2)]) == "| r | 2 | 1 | 0.300 | 0.225 |"
