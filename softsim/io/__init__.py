"""Export of simulation results: VTU snapshots of a body and ParaView time series (``.pvd``)."""
from .series import VTUSeries
from .vtu import element_stresses, write_vtu

__all__ = ["write_vtu", "element_stresses", "VTUSeries"]
