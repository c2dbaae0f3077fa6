"""Export of simulation results: VTU snapshots of a body, ParaView time series (``.pvd``) with
every component (cables, cavity walls, obstacles, the floor: :mod:`softsim.io.parts`), their reader
(:func:`read_run_folder`) and CSV tables with integer columns as integers, result-file paths relative to their folder."""
from .paths import relative_to_folder
from .run_folder import RunFolder, read_run_folder
from .series import VTUSeries
from .table import write_csv_table
from .vtu import element_stresses, write_vtu

__all__ = ["write_vtu", "element_stresses", "VTUSeries", "write_csv_table", "relative_to_folder",
           "read_run_folder", "RunFolder"]
