"""Export of simulation results: VTU snapshots of a body, ParaView time series (``.pvd``) and CSV
tables with integer columns as integers, result-file paths relative to their folder."""
from .paths import relative_to_folder
from .series import VTUSeries
from .table import write_csv_table
from .vtu import element_stresses, write_vtu

__all__ = ["write_vtu", "element_stresses", "VTUSeries", "write_csv_table", "relative_to_folder"]
