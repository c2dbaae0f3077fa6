"""softsim.apps.control.run on stand-in plants: the oracle's premise is checked on the executed
steps, and a robot that fails mid-run keeps what it executed while the other planners go on."""
import json

import numpy as np
from learning.data import read_trajectory, wrap_degrees
from learning.planning import increment_step_model, line_path

from softsim.apps.control.run import PlannerSettings, run_control
from softsim.errors import ActuationError


class Plant:
    """A planar robot in mm/deg: stride 0.3 (l1 + l2), turn (l1 - l2) deg; optionally longer strides
    further along +y1 (not rigid-invariant), or failing at a given step."""

    def __init__(self, stretch_per_mm=0.0, fail_at=None):
        self.stretch, self.fail_at, self.x, self.steps, self.settings = stretch_per_mm, fail_at, np.zeros(3), 0, {}

    def increment(self, x, u):
        stride = 0.3 * (u[0] + u[1]) * (1.0 + self.stretch * x[0])
        th = np.radians(x[2])
        return np.array([stride * np.cos(th), stride * np.sin(th), u[0] - u[1]])

    def reset(self, state):
        self.x = np.asarray(state, dtype=float).copy()
        return self.x.copy()

    def step(self, u):
        if self.fail_at is not None and self.steps == self.fail_at:
            self.steps = 0
            raise ActuationError("the body cannot reach these pulls")
        self.steps += 1
        self.x = self.x + self.increment(self.x, u)
        self.x[2] = wrap_degrees(self.x[2])
        return self.x.copy()


def model_of(plant):
    return increment_step_model(lambda Z: np.array([plant.increment([0, 0, z[2]], z[:2]) for z in Z]))


SETTINGS = PlannerSettings(0.0, 30.0, grid=7, samples=0, horizon=1)
QUIET = {"log": lambda message: None, "dpi": 40}


def test_a_robot_whose_step_depends_on_where_it_is_makes_the_oracle_inexact_and_says_so(tmp_path):
    plant = Plant(stretch_per_mm=0.01)
    messages = []
    summary = run_control(line_path(40.0, spacing_mm=8.0), {"DL": model_of(Plant())}, plant, tmp_path, SETTINGS,
                          log=messages.append, dpi=40)
    assert summary["oracle"]["exact"] is False
    assert any("oracle is not exact" in m for m in messages)
    rigid = run_control(line_path(40.0, spacing_mm=8.0), {}, Plant(), tmp_path / "rigid", SETTINGS, **QUIET)
    assert rigid["oracle"]["exact"] is True


def test_a_failing_robot_keeps_the_executed_steps_and_the_other_planners_run(tmp_path):
    plant = Plant(fail_at=3)
    model = model_of(Plant())
    summary = run_control(line_path(40.0, spacing_mm=8.0), {"DL": model}, plant, tmp_path, SETTINGS,
                          oracle=False, **QUIET)
    assert summary["runs"]["DL"]["failure"].startswith("ActuationError: the body cannot reach")
    assert summary["rows"] == [] and summary["status"] == "done"
    executed = read_trajectory(tmp_path / "trajectories" / "DL.csv")   # a whole file of the steps it took
    assert executed.n_steps == 3 == summary["runs"]["DL"]["executed_steps"]
    replay = Plant()
    np.testing.assert_allclose([replay.reset(executed.states[0])] + [replay.step(u) for u in executed.inputs],
                               executed.states, atol=1e-12)
    assert json.loads((tmp_path / "control.json").read_text())["runs"]["DL"]["failure"]


def scores(rows):
    """The table without its wall-time columns."""
    return [{k: v for k, v in r.items() if k not in ("plan_ms", "robot_s")} for r in rows]


class Interrupt(Exception):
    """A kill stand-in: raised by the plant after a number of steps."""


class CountingPlant(Plant):
    """Counts the steps it simulates; raises Interrupt at step ``stop_after`` (once)."""

    def __init__(self, stop_after=None):
        super().__init__()
        self.simulated, self.stop_after = 0, stop_after

    def step(self, u):
        if self.stop_after is not None and self.simulated == self.stop_after:
            self.stop_after = None
            raise Interrupt()
        self.simulated += 1
        return super().step(u)


RESUME = {**QUIET, "resume": True, "figure": False}


def test_a_resumed_run_keeps_the_oracle_table_and_the_finished_planners_and_ends_equal(tmp_path):
    path, models = line_path(40.0, spacing_mm=8.0), {"DL": model_of(Plant()), "other": model_of(Plant())}
    whole = run_control(path, models, CountingPlant(), tmp_path / "whole", SETTINGS, **{**QUIET, "figure": False})
    n_candidates, n_steps = whole["candidates"], whole["steps"]
    # killed during "DL" (the second planner): the oracle's table and the oracle's run are finished
    plant = CountingPlant(stop_after=n_candidates + n_steps + 2)
    try:
        run_control(path, models, plant, tmp_path / "killed", SETTINGS, **RESUME)
    except Interrupt:
        pass
    again = CountingPlant()
    resumed = run_control(path, models, again, tmp_path / "killed", SETTINGS, **RESUME)
    assert resumed["resumed"] == ["oracle"]
    assert again.simulated == 2 * n_steps                        # DL and other only: no oracle step again
    assert scores(resumed["rows"]) == scores(whole["rows"])
    # everything finished: a third run simulates nothing
    idle = CountingPlant()
    third = run_control(path, models, idle, tmp_path / "killed", SETTINGS, **RESUME)
    assert idle.simulated == 0 and third["resumed"] == ["oracle", "DL", "other"] and scores(third["rows"]) == scores(whole["rows"])
    # another model identity (or settings) is another run: everything runs again
    fresh = CountingPlant()
    run_control(path, models, fresh, tmp_path / "killed", SETTINGS, identity="retrained", **RESUME)
    assert fresh.simulated == n_candidates + 3 * n_steps
