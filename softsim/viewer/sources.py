"""Opening what ``softsim view`` is given: a run folder (its ``.pvd`` series), one ``.pvd`` file,
a robot experiment's folder (trajectory CSVs) or one trajectory CSV."""
from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from .run_frames import PvdRun, SeriesGroup, companions, series_in
from .trajectory import TrajectoryRun, is_trajectory, trajectories_in


def open_run(path, series: str | None = None, mesh=None):
    """The frame source for ``path``.

    Parameters
    ----------
    path : folder, ``.pvd`` file or trajectory ``.csv``
    series : str, optional
        Which series of a folder (a ``.pvd`` stem, or a trajectory's stem); default the longest
        ``.pvd`` series together with the series of the same run's other bodies
        (:func:`~.run_frames.companions`: same times, other rest positions), else the first
        trajectory.
    mesh : path, optional
        The robot's rest mesh for a trajectory (default: the shipped inchworm mesh).
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: no such run folder or file")
    if path.is_file():
        if path.suffix.lower() == ".pvd":
            return PvdRun(path)
        if path.suffix.lower() == ".csv" and is_trajectory(path):
            return TrajectoryRun(path, mesh)
        raise ConfigError(f"{path}: expected a run folder, a .pvd series or a trajectory .csv")
    pvds = series_in(path)
    csvs = trajectories_in(path)
    if series is not None:
        for p in pvds:
            if p.stem == series:
                return PvdRun(p)
        for p in csvs:
            if p.stem == series:
                return TrajectoryRun(p, mesh)
        names = sorted({p.stem for p in pvds} | {p.stem for p in csvs})
        raise ConfigError(f"{path}: no series {series!r}; it has {', '.join(names) or 'none'}")
    if pvds:
        runs = companions([PvdRun(p) for p in pvds])
        return runs[0] if len(runs) == 1 else SeriesGroup(runs)
    if csvs:
        return TrajectoryRun(csvs[0], mesh)
    raise ConfigError(f"{path}: no .pvd series and no trajectory CSV (step,y1_mm,y2_mm,theta_deg) in this folder")
