"""Experiment configuration: a TOML file (stdlib ``tomllib``) with documented, checked keys.

A configuration has nine tables. Every key is optional; a missing key takes the value of the
preset named by ``experiment.base`` (``"quick"`` or ``"paper"``) or, without a base, the
default listed below (the defaults are the paper's scale, section VI of the paper).
Unknown tables or keys, and values of the wrong type, raise :class:`~softsim.errors.ConfigError`
naming the valid keys.

``[experiment]``
    ``name`` (str)            -- label used in the report.
    ``base`` (str)            -- preset to inherit from: ``"quick"``, ``"paper"`` or ``""`` (none).
    ``seed`` (int)            -- base seed; trajectory seeds are derived from it (see
                                 :func:`softsim.apps.experiment.plan.trajectory_plan`).
``[robot]``
    ``factory`` (str)         -- which robot (:mod:`softsim.apps.experiment.robots`):
                                 ``"inchworm-floor"`` (the default and the presets': the FEM
                                 robot on the floor z = 0 with gravity, IPC contact and friction,
                                 its legs the paper's fixed boxes), ``"inchworm"`` (the same robot
                                 without floor or gravity), ``"inchworm-floor-friction"`` (on the floor
                                 with friction legs: mu_down / mu_up) or ``"fake"`` (an analytic
                                 stand-in for tests and demos, see
                                 :mod:`softsim.apps.experiment.fake_robot`). The report and
                                 ``summary.json`` (``robot_model``) state which robot ran.
    ``target_tets`` (int)     -- approximate tetrahedron count of the body mesh.
    ``mode`` (str)            -- simulation mode of the gait step, e.g. ``"quasi-static"``.
    ``params`` (table)        -- any further robot parameters, passed verbatim to the robot
                                 (``InchwormParams`` field overrides; the floor robots also take
                                 ``floor = {...}``, ``FloorParams`` fields other than
                                 ``contact_mode``, e.g. ``params = {floor = {warm_start = true}}``).
                                 A file (or ``replace``) that names another ``factory`` than its
                                 base and no ``params`` does not inherit the base's ``params``.
``[collection]``
    ``train_random`` (int)        -- number of random-input training trajectories.
    ``train_map_tracking`` (int)  -- number of map-tracking-input training trajectories.
    ``train_steps`` (int)         -- gait steps per training trajectory.
    ``test_steps`` (list of int)  -- gait steps of each (random-input) test trajectory.
    ``start_pose`` (list of 3 float) -- start pose ``[y1 mm, y2 mm, theta deg]``.
    ``input_low_mm``, ``input_high_mm`` (float) -- bounds of the cable pulls l1, l2 in mm.
    ``chunk_steps`` (int)         -- steps per flushed chunk (and robot checkpoint).
    ``workers`` (int)             -- local worker processes (trajectories run in parallel).
    ``scheduler`` (str)           -- Dask scheduler address ``tcp://host:port`` (``""``: none).
    ``dask_local`` (int)          -- start a Dask ``LocalCluster`` with this many workers (0: no).
    ``progress`` (bool)           -- show progress bars.
    ``on_failure`` (str)          -- when the simulator fails at a step: ``"error"`` (stop with a
                                     clear error, partial data kept) or ``"truncate"`` (end that
                                     trajectory there; recorded in its sidecar and the report).
    ``map_tracking`` (table)      -- extra keyword arguments of the map-tracking policy.
``[learning]``
    ``lattice_low``, ``lattice_high``, ``lattice_spacing`` (float) -- RBF centres on
                                 ``[low:spacing:high]^3`` in normalised units (paper: -1.2, 1.2, 0.15).
    ``eta`` (float)           -- RBF width (0: equal to the spacing).
    ``passes`` (int)          -- passes over each training trajectory (paper: 300).
    ``a``, ``alpha``, ``p``, ``ts`` (float) -- the constants of eqs 3-4 (0.5, 1.5, 10, 1).
    ``combination`` (str)     -- weight combination of eq 11: ``"max"`` (paper) or ``"sum"``.
    ``coverage_threshold`` (float) -- activation above which a node counts as excited.
    ``coverage_lattice_spacing`` (float) -- spacing of the lattice on which excitation and coverage
                                 are measured (the report, Figs 4-5) and which the map-tracking
                                 policy fills; width = spacing (paper: 0.15, the model's lattice).
    ``estimator_b`` (float)   -- the estimator constant b of eq 12 (must satisfy -1/Ts < b < 0).
    ``improved`` (bool)       -- also train the improved DL (``DL_rls``: the RLS identifier of
                                 :mod:`learning.recursive`, information-weighted combination, eta and
                                 ridge chosen on held-out steps) beside the faithful eqs 3/4/9/11.
    ``improved_lattice_spacing`` (float) -- its lattice spacing (paper: 0.15, 17^3 nodes).
    ``improved_eta_factors`` (list of float) -- candidate widths eta, in units of that spacing.
    ``improved_ridges`` (list of float) -- candidate ridges (P[0] = I / ridge).
    ``improved_cutoff`` (float) -- sparse activation radius of the improved DL, in widths.
    ``validation_fraction`` (float) -- fraction of each training trajectory's steps held out (whole
                                 blocks) to choose eta and the ridge.
    ``validation_block`` (int) -- consecutive steps per held-out block.
    ``convergence`` (bool)    -- run the convergence study (E vs passes and vs trajectory length of
                                 the DL models against ridge-on-RBF; about twice the faithful DL's
                                 training time) and draw its figure.
``[measurement]``
    The measurement model of :mod:`softsim.apps.experiment.measurement` (what separates a real
    robot's log from the simulator's truth). With ``enabled = true`` every trajectory is collected
    through it: the CSV holds the measured record and the ground truth, and the experiment
    reports two regimes side by side: *clean* (trained and tested on the truth) and *realistic*
    (trained and tested on the measured record).
    ``enabled`` (bool)        -- collect through the model.
    ``sensor_position_mm``, ``sensor_angle_deg`` (float) -- standard deviation of the pose sensor's
                                 noise on y1, y2 (mm) and theta (deg); motion capture ~0.5 / 0.5.
    ``actuation_mm`` (float)  -- standard deviation of the applied cable pulls (mm).
    ``backlash_mm`` (float)   -- play of each cable drive (mm).
    ``history`` (float)       -- lag factor in [0, 1): unmodelled dependence on the previous step.
    ``seed`` (int)            -- seed of the noise (combined with each trajectory's seed).
``[evaluation]``
    ``baselines`` (list of str) -- baselines to fit: any of ``tree, tree_ensemble, gpr,
                                 svr_rbf, svr_linear, ridge_rbf``.
    ``gpr_max_samples`` (int)  -- the Gaussian process is fitted on at most this many training
                                 pairs (a seeded random subset; its cost grows as n^3).
    ``dl_factor`` (float)      -- the report's checks fail when a DL model's error E is more than
                                 this factor times the best of the paper's five baselines in some
                                 row of Table I (the paper's claim: DL is among the best; 1.2).
    ``dl_ridge_factor`` (float) -- on clean data, the check fails when the improved DL's E is more
                                 than this factor times ridge-on-RBF's (its own limit; 2).
``[figures]``
    ``enabled`` (bool)        -- draw the figures.
    ``dpi`` (int)             -- resolution of the PNG files.
``[control]``
    Closed-loop path tracking with the learned models, after the evaluation
    (:mod:`softsim.apps.experiment.control_stage`; the same run as ``softsim control``): the
    simulated robot follows a reference path, planned by sampling MPC with the clean-data DL
    model, the improved DL, the best baseline and an oracle that plans with the simulator.
    ``enabled`` (bool)        -- run the stage.
    ``path`` (str)            -- ``"circle"``, ``"line"`` or a CSV file of points ``y1_mm,y2_mm``.
    ``radius_mm``, ``turns`` (float) -- the circle (centred at (0, radius): starts at the origin).
    ``length_mm``, ``direction_deg`` (float) -- the line.
    ``spacing_mm`` (float)    -- waypoint spacing = the length of one step (mm).
    ``steps`` (int)           -- steps per planner (0: the path's own).
    ``grid`` (int)            -- candidate inputs on a grid x grid lattice of the input box (0: none).
    ``samples`` (int)         -- further seeded random candidates.
    ``seed`` (int)            -- their seed.
    ``horizon`` (int)         -- steps scored ahead; ``beam`` (int) -- first inputs continued over it (0: all).
    ``heading_weight_mm`` (float) -- mm of position error worth one radian of heading error.
    ``baseline`` (str)        -- the baseline that plans too: ``"best"`` (the paper's baseline with
                                 the lowest geometric-mean error over the clean Table I), a name of
                                 ``[evaluation] baselines``, or ``""`` (none).
    ``improved`` (bool)       -- also plan with the improved DL (when ``[learning] improved``).
    ``dl_factor`` (float)     -- the report's check fails when a DL model's position RMS error is
                                 more than this factor times the oracle's (issue 14: 2).
``[comparison]``
    The same experiment, small, on a second robot, reported side by side with the main one
    (:mod:`softsim.apps.experiment.comparison`): per-step motion at fixed pulls and Table I.
    ``enabled`` (bool)        -- run it (the quick preset: the floor robot beside the no-floor one).
    ``factory`` (str)         -- the second robot (a ``[robot] factory`` other than the main one);
                                 ``target_tets`` and ``mode`` are the main robot's.
    ``params`` (table)        -- its ``[robot] params``.
    ``train_random`` (int), ``train_steps`` (int), ``test_steps`` (list of int) -- its collection:
                                 the main plan's first random training and test trajectories
                                 (same names and seeds), this long.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from learning.names import BASELINE_NAMES

from ...errors import ConfigError
from .robots import ROBOT_FACTORIES

PRESETS = ("quick", "paper")
#: What a failing simulator step does to a trajectory (``[collection] on_failure``).
ON_FAILURE = ("error", "truncate")


@dataclass(frozen=True)
class ExperimentSection:
    name: str = "paper"
    base: str = ""
    seed: int = 0


@dataclass(frozen=True)
class RobotSection:
    factory: str = "inchworm-floor"
    target_tets: int = 3000
    mode: str = "quasi-static"
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class CollectionSection:
    train_random: int = 4
    train_map_tracking: int = 4
    train_steps: int = 4000
    test_steps: list = field(default_factory=lambda: [80, 141, 619, 7649])
    start_pose: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    input_low_mm: float = 0.0
    input_high_mm: float = 30.0
    chunk_steps: int = 50
    workers: int = 2
    scheduler: str = ""
    dask_local: int = 0
    progress: bool = True
    on_failure: str = "error"
    map_tracking: dict = field(default_factory=dict)


@dataclass(frozen=True)
class LearningSection:
    lattice_low: float = -1.2
    lattice_high: float = 1.2
    lattice_spacing: float = 0.15
    eta: float = 0.0
    passes: int = 300
    a: float = 0.5
    alpha: float = 1.5
    p: float = 10.0
    ts: float = 1.0
    combination: str = "max"
    coverage_threshold: float = 0.5
    coverage_lattice_spacing: float = 0.15
    estimator_b: float = -0.8
    improved: bool = True
    improved_lattice_spacing: float = 0.15
    improved_eta_factors: list = field(default_factory=lambda: [1.0, 1.5, 2.0])
    improved_ridges: list = field(default_factory=lambda: [1e-3, 1e-2, 1e-1, 1.0])
    improved_cutoff: float = 3.0
    validation_fraction: float = 0.2
    validation_block: int = 20
    convergence: bool = True


@dataclass(frozen=True)
class MeasurementSection:
    enabled: bool = False
    sensor_position_mm: float = 0.0
    sensor_angle_deg: float = 0.0
    actuation_mm: float = 0.0
    backlash_mm: float = 0.0
    history: float = 0.0
    seed: int = 0

    def model_settings(self) -> dict:
        """Settings of :class:`~softsim.apps.experiment.measurement.MeasurementModel` (``{}``: off)."""
        if not self.enabled:
            return {}
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "enabled"}


@dataclass(frozen=True)
class EvaluationSection:
    baselines: list = field(default_factory=lambda: list(BASELINE_NAMES))
    gpr_max_samples: int = 2000
    dl_factor: float = 1.2
    dl_ridge_factor: float = 2.0


@dataclass(frozen=True)
class FiguresSection:
    enabled: bool = True
    dpi: int = 120


@dataclass(frozen=True)
class ControlSection:
    enabled: bool = True
    path: str = "circle"
    radius_mm: float = 100.0
    turns: float = 1.0
    length_mm: float = 200.0
    direction_deg: float = 0.0
    spacing_mm: float = 10.0
    steps: int = 0
    grid: int = 11
    samples: int = 80
    seed: int = 0
    horizon: int = 2
    beam: int = 24
    heading_weight_mm: float = 10.0
    baseline: str = "best"
    improved: bool = True
    dl_factor: float = 2.0


@dataclass(frozen=True)
class ComparisonSection:
    enabled: bool = False
    factory: str = "inchworm"
    params: dict = field(default_factory=dict)
    train_random: int = 2
    train_steps: int = 300
    test_steps: list = field(default_factory=lambda: [40, 80])


SECTIONS = {
    "experiment": ExperimentSection,
    "robot": RobotSection,
    "collection": CollectionSection,
    "learning": LearningSection,
    "measurement": MeasurementSection,
    "evaluation": EvaluationSection,
    "figures": FiguresSection,
    "control": ControlSection,
    "comparison": ComparisonSection,
}

# Element types of list-valued keys and exact lengths where fixed.
_LIST_ITEMS = {("collection", "test_steps"): (int, None), ("collection", "start_pose"): (float, 3),
               ("evaluation", "baselines"): (str, None), ("learning", "improved_eta_factors"): (float, None),
               ("learning", "improved_ridges"): (float, None),
               ("comparison", "test_steps"): (int, None)}


@dataclass(frozen=True)
class ExperimentConfig:
    """A validated experiment configuration (one attribute per TOML table)."""

    experiment: ExperimentSection = field(default_factory=ExperimentSection)
    robot: RobotSection = field(default_factory=RobotSection)
    collection: CollectionSection = field(default_factory=CollectionSection)
    learning: LearningSection = field(default_factory=LearningSection)
    measurement: MeasurementSection = field(default_factory=MeasurementSection)
    evaluation: EvaluationSection = field(default_factory=EvaluationSection)
    figures: FiguresSection = field(default_factory=FiguresSection)
    control: ControlSection = field(default_factory=ControlSection)
    comparison: ComparisonSection = field(default_factory=ComparisonSection)
    source: str = "defaults"

    def to_dict(self) -> dict:
        """The settings as nested plain dicts (TOML-serialisable, see :func:`dump_toml`)."""
        return {name: dataclasses.asdict(getattr(self, name)) for name in SECTIONS}

    def with_robot(self, factory: str) -> "ExperimentConfig":
        """A copy whose ``[robot] factory`` is ``factory`` (the commands' ``--robot``): another
        factory's ``params`` are dropped (they belong to the robot they were written for, e.g. the
        presets' floor settings), and a ``[comparison]`` with that same robot is switched off."""
        if factory == self.robot.factory:
            return self
        sections = {"robot": {"factory": factory}}
        if self.comparison.enabled and self.comparison.factory == factory and not self.comparison.params:
            sections["comparison"] = {"enabled": False}
        return self.replace(**sections)

    def replace(self, **sections: Mapping[str, Any]) -> "ExperimentConfig":
        """A copy with some keys changed, e.g. ``cfg.replace(robot={"factory": "fake"})``."""
        merged = self.to_dict()
        robot = dict(sections.get("robot", {}))
        if "factory" in robot and robot["factory"] != self.robot.factory and "params" not in robot:
            merged["robot"]["params"] = {}   # another robot: the params were this robot's
        for name, values in sections.items():
            if name not in SECTIONS:
                raise ConfigError(f"unknown config table [{name}]; valid tables: {', '.join(SECTIONS)}")
            merged[name] = {**merged[name], **dict(values)}
        return _build(merged, self.source)


# ----------------------------------------------------------------------------------------------
def load_config(name_or_path: str | Path = "quick") -> ExperimentConfig:
    """Load a preset (``"quick"``, ``"paper"``) or a TOML file.

    Raises
    ------
    ConfigError
        The file is missing or not valid TOML, or a table, key or value is invalid.
    """
    text, source = _read_source(name_or_path)
    return parse_config(text, source)


def parse_config(text: str, source: str = "<string>") -> ExperimentConfig:
    """Parse and validate TOML text (see the module docstring for the keys)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: invalid TOML: {exc}") from None
    if not any(raw.values()):
        raise ConfigError(f"{source}: the configuration is empty (it would run the paper-scale defaults, hours); "
                          "start it with [experiment] base = \"quick\" (or \"paper\") and override keys")
    _check_tables(raw, source)
    base = raw.get("experiment", {}).get("base", "")
    if base:
        if base not in PRESETS:
            raise ConfigError(f"{source}: [experiment] base = {base!r}; valid presets: {', '.join(PRESETS)}")
        if Path(source).name == f"{base}.toml":
            raise ConfigError(f"{source}: a preset cannot be its own base")
        merged = load_config(base).to_dict()
    else:
        merged = ExperimentConfig().to_dict()
    robot = raw.get("robot", {})
    if "factory" in robot and robot["factory"] != merged["robot"]["factory"] and "params" not in robot:
        merged["robot"]["params"] = {}   # the base's params belong to its robot (the presets' floor settings)
    for name, values in raw.items():
        merged[name] = {**merged[name], **values}
    return _build(merged, source, raw)


def preset_path(name: str) -> Path:
    """Path of a shipped preset TOML file."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; valid presets: {', '.join(PRESETS)}")
    return Path(str(resources.files("softsim") / "configs" / f"{name}.toml"))


def portable_source(source: str) -> str:
    """``source`` (an :attr:`ExperimentConfig.source`) as a record that names nothing of this machine.

    A shipped preset is read from its installed file, an absolute path (``/home/.../paper.toml``);
    it is recorded as its path inside the package, ``softsim/configs/paper.toml``. Anything else
    (the user's file, as typed on the command line) is returned unchanged.
    """
    for name in PRESETS:
        if source == str(preset_path(name)):
            return f"softsim/configs/{name}.toml"
    return source


def dump_toml(config: ExperimentConfig) -> str:
    """The configuration as TOML text that :func:`parse_config` reads back to an equal config."""
    lines = []
    for name, values in config.to_dict().items():
        lines.append(f"[{name}]")
        for key, value in values.items():
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
def _read_source(name_or_path):
    name = str(name_or_path)
    if name in PRESETS:
        path = preset_path(name)
    else:
        path = Path(name)
        if not path.is_file():
            raise ConfigError(f"config {name!r} is neither a preset ({', '.join(PRESETS)}) nor an existing file")
    try:
        return path.read_text(encoding="utf-8"), str(path)
    except OSError as exc:
        raise ConfigError(f"cannot read config {path}: {exc}") from None


def _check_tables(raw, source):
    for name, values in raw.items():
        if name not in SECTIONS:
            raise ConfigError(f"{source}: unknown table [{name}]; valid tables: {', '.join(SECTIONS)}")
        if not isinstance(values, dict):
            raise ConfigError(f"{source}: {name!r} must be a table [{name}]")
        valid = [f.name for f in fields(SECTIONS[name])]
        for key in values:
            if key not in valid:
                raise ConfigError(f"{source}: unknown key {key!r} in [{name}]; valid keys: {', '.join(valid)}")


def _build(merged, source, raw=None):
    _check_tables(merged, source)
    sections = {}
    for name, cls in SECTIONS.items():
        values = {}
        for f in fields(cls):
            if f.name not in merged.get(name, {}):
                continue
            values[f.name] = _coerce(name, f, merged[name][f.name], source)
        sections[name] = cls(**values)
    config = ExperimentConfig(**sections, source=source)
    _check_values(config, source)
    return config


def _coerce(section, f, value, source):
    where = f"{source}: [{section}] {f.name}"
    default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
    kind = type(default)
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer, got {value!r}")
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{where} must be a finite number, got {value!r}")
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {value!r}")
        return value
    if kind is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a table, got {value!r}")
        return dict(value)
    if kind is list:
        item_type, length = _LIST_ITEMS[(section, f.name)]
        if not isinstance(value, list):
            raise ConfigError(f"{where} must be a list, got {value!r}")
        if length is not None and len(value) != length:
            raise ConfigError(f"{where} must have {length} entries, got {len(value)}")
        probe = dataclasses.field(default=item_type())
        probe.name = f"{f.name}[]"
        return [_coerce(section, probe, v, source) for v in value]
    raise AssertionError(f"unsupported config type {kind}")  # pragma: no cover


def _check_values(cfg, source):
    def fail(msg):
        raise ConfigError(f"{source}: {msg}")

    if cfg.robot.factory not in ROBOT_FACTORIES:
        fail(f"[robot] factory = {cfg.robot.factory!r}; valid factories: {', '.join(ROBOT_FACTORIES)}")
    c = cfg.collection
    for key in ("train_random", "train_map_tracking", "dask_local"):
        if getattr(c, key) < 0:
            fail(f"[collection] {key} must be >= 0")
    if c.train_random + c.train_map_tracking == 0:
        fail("[collection] needs at least one training trajectory (train_random + train_map_tracking > 0)")
    for key in ("train_steps", "chunk_steps", "workers"):
        if getattr(c, key) < 1:
            fail(f"[collection] {key} must be >= 1")
    if not c.test_steps or min(c.test_steps) < 1:
        fail("[collection] test_steps must be a non-empty list of positive integers")
    if not c.input_low_mm < c.input_high_mm:
        fail("[collection] input_low_mm must be < input_high_mm")
    if c.on_failure not in ON_FAILURE:
        fail(f"[collection] on_failure = {c.on_failure!r}; valid: {', '.join(ON_FAILURE)}")
    if c.scheduler and c.dask_local:
        fail("[collection] give either scheduler or dask_local, not both")
    if c.scheduler and not c.scheduler.startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://")):
        fail(f"[collection] scheduler must be an address like tcp://host:8786, got {c.scheduler!r}")
    le = cfg.learning
    if not le.lattice_low < le.lattice_high or le.lattice_spacing <= 0:
        fail("[learning] needs lattice_low < lattice_high and lattice_spacing > 0")
    if le.eta < 0 or le.passes < 1 or le.ts <= 0 or le.p <= 0 or le.alpha <= 0:
        fail("[learning] needs eta >= 0, passes >= 1, ts > 0, p > 0, alpha > 0")
    if not -1.0 / le.ts < le.estimator_b < 0.0:
        fail(f"[learning] estimator_b = {le.estimator_b} must satisfy -1/ts < b < 0 (eq 12)")
    for key in ("lattice_spacing", "coverage_lattice_spacing"):
        n = (le.lattice_high - le.lattice_low) / getattr(le, key)
        if getattr(le, key) <= 0 or abs(n - round(n)) > 1e-9:
            fail(f"[learning] {key} = {getattr(le, key)} must divide lattice_high - lattice_low")
    if le.combination not in ("max", "sum"):
        fail(f"[learning] combination = {le.combination!r}; valid: max, sum")
    if not 0.0 < le.coverage_threshold < 1.0:
        fail("[learning] coverage_threshold must be in (0, 1)")
    n = (le.lattice_high - le.lattice_low) / le.improved_lattice_spacing if le.improved_lattice_spacing > 0 else 0.5
    if le.improved_lattice_spacing <= 0 or abs(n - round(n)) > 1e-9:
        fail(f"[learning] improved_lattice_spacing = {le.improved_lattice_spacing} must divide "
             "lattice_high - lattice_low")
    if not le.improved_eta_factors or min(le.improved_eta_factors) <= 0:
        fail("[learning] improved_eta_factors must be a non-empty list of positive numbers")
    if not le.improved_ridges or min(le.improved_ridges) <= 0:
        fail("[learning] improved_ridges must be a non-empty list of positive numbers")
    if le.improved_cutoff <= 0:
        fail("[learning] improved_cutoff must be > 0")
    if not 0.0 < le.validation_fraction < 0.5:
        fail("[learning] validation_fraction must be in (0, 0.5)")
    if le.validation_block < 1:
        fail("[learning] validation_block must be >= 1")
    me = cfg.measurement
    for key in ("sensor_position_mm", "sensor_angle_deg", "actuation_mm", "backlash_mm"):
        if getattr(me, key) < 0:
            fail(f"[measurement] {key} must be >= 0")
    if not 0.0 <= me.history < 1.0:
        fail("[measurement] history must be in [0, 1)")
    if me.seed < 0:
        fail("[measurement] seed must be >= 0")
    if cfg.evaluation.dl_factor < 1.0 or cfg.evaluation.dl_ridge_factor < 1.0:
        fail("[evaluation] dl_factor and dl_ridge_factor must be >= 1")
    unknown = [b for b in cfg.evaluation.baselines if b not in BASELINE_NAMES]
    if unknown:
        fail(f"[evaluation] unknown baselines {unknown}; valid baselines: {', '.join(BASELINE_NAMES)}")
    if cfg.evaluation.gpr_max_samples < 10:
        fail("[evaluation] gpr_max_samples must be >= 10")
    if cfg.figures.dpi < 10:
        fail("[figures] dpi must be >= 10")
    _check_control(cfg.control, cfg.evaluation, fail)
    _check_comparison(cfg.comparison, cfg.robot, fail)


def _check_comparison(cm, robot, fail):
    if not cm.enabled:
        return
    if cm.factory not in ROBOT_FACTORIES:
        fail(f"[comparison] factory = {cm.factory!r}; valid factories: {', '.join(ROBOT_FACTORIES)}")
    if cm.factory == robot.factory and cm.params == robot.params:
        fail(f"[comparison] names the main robot ({cm.factory!r}, the same params): compare with another one")
    if cm.train_random < 1 or cm.train_steps < 1:
        fail("[comparison] needs train_random >= 1 and train_steps >= 1")
    if not cm.test_steps or min(cm.test_steps) < 1:
        fail("[comparison] test_steps must be a non-empty list of positive integers")


#: The analytic reference paths of ``[control] path`` (anything else is a points file).
CONTROL_PATHS = ("circle", "line")


def _check_control(co, evaluation, fail):
    if co.path not in CONTROL_PATHS and co.enabled and not Path(co.path).is_file():
        fail(f"[control] path = {co.path!r} is neither {' nor '.join(CONTROL_PATHS)} nor an existing points file")
    for key in ("radius_mm", "turns", "length_mm", "spacing_mm"):
        if not getattr(co, key) > 0:
            fail(f"[control] {key} must be > 0, got {getattr(co, key)}")
    if co.heading_weight_mm < 0:
        fail(f"[control] heading_weight_mm must be >= 0, got {co.heading_weight_mm}")
    if co.steps < 0:
        fail(f"[control] steps must be >= 0 (0: the path's own), got {co.steps}")
    if co.grid < 0 or co.grid == 1:
        fail(f"[control] grid must be 0 (no grid) or at least 2 (the box's corners), got {co.grid}")
    if co.samples < 0 or co.seed < 0 or co.beam < 0:
        fail("[control] samples, seed and beam must be >= 0")
    if co.grid == 0 and co.samples == 0:
        fail("[control] grid = 0 and samples = 0 leave the planner no candidate inputs")
    if not 1 <= co.horizon <= 5:
        fail(f"[control] horizon must be in 1..5, got {co.horizon}")
    if co.baseline not in ("best", "") and co.baseline not in evaluation.baselines:
        fail(f"[control] baseline = {co.baseline!r}; valid: \"best\", \"\" (none) or one of [evaluation] "
             f"baselines ({', '.join(evaluation.baselines)})")
    if co.dl_factor < 1.0:
        fail(f"[control] dl_factor must be >= 1, got {co.dl_factor}")


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise ConfigError(f"cannot write {value!r} to TOML")


def _toml_key(key):
    return key if key.replace("_", "").replace("-", "").isalnum() else _toml_value(str(key))
